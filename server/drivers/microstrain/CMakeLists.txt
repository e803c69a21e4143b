# magnav_microstrain: MIP parser (pure), message builders, tilt-compensated heading, session.
# std + POSIX only (via magnav_device_io).
add_library(magnav_microstrain STATIC
  mip_parser.cc
  mip_messages.cc
  mag_heading.cc
  session.cc
)
target_include_directories(magnav_microstrain PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_microstrain PUBLIC magnav_device_io PRIVATE magnav_warnings)
