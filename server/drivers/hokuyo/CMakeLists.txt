# magnav_hokuyo: SCIP 2.0 parser (pure), sensor clock, and the session over a byte stream.
# std + POSIX only (via magnav_device_io). nav_scan.h is header-only and needs nav/types.h.
add_library(magnav_hokuyo STATIC
  scip_parser.cc
  scip_messages.cc
  scip_encoder.cc
  sensor_clock.cc
  scan.cc
  session.cc
)
target_include_directories(magnav_hokuyo PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_hokuyo PUBLIC magnav_device_io PRIVATE magnav_warnings)
