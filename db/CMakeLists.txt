# magnav_db: SQLite storage. Depends on magnav_nav types and SQLite only.
add_library(magnav_db STATIC
  db_placeholder.cc
)
target_include_directories(magnav_db PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(magnav_db PUBLIC magnav_nav SQLite::SQLite3 Threads::Threads PRIVATE magnav_warnings)
