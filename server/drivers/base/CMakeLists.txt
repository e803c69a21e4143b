# magnav_base: the differential-drive base link, supervisor side (std + POSIX only), and
# magnav_base_reference: the base side in C99 (reference/), which the tests' fake base runs.
enable_language(C)
add_library(magnav_base STATIC base_link.cc session.cc)
target_include_directories(magnav_base PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_base PUBLIC magnav_device_io PRIVATE magnav_warnings)

add_library(magnav_base_reference STATIC reference/magnav_base.c)
set_target_properties(magnav_base_reference PROPERTIES C_STANDARD 99 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_include_directories(magnav_base_reference PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/reference)
target_link_libraries(magnav_base_reference PRIVATE magnav_warnings)
