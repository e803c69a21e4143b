# magnav_db: SQLite storage. Depends on magnav_nav types, SQLite and nlohmann-json (route files).
add_library(magnav_db STATIC
  checksum.cc
  database.cc
  route_file.cc
  route_file_csv.cc
  route_file_json.cc
  route_file_meta.cc
  route_repository.cc
  run_repository.cc
  run_types.cc
  run_writer.cc
  safety_latch.cc
  session_marker.cc
  sample_columns.cc
  schema.cc
  sqlite.cc
)
target_include_directories(magnav_db PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_db
  PUBLIC magnav_nav SQLite::SQLite3 Threads::Threads
  PRIVATE nlohmann_json::nlohmann_json magnav_warnings)
