# magnav_device_io: serial tty (termios) and TCP byte streams with poll timeouts. std + POSIX only.
add_library(magnav_device_io STATIC device_io.cc)
target_include_directories(magnav_device_io PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_device_io PRIVATE magnav_warnings)
