# Dashboard tests (node's built-in test runner, TAP output).
#  web_unit:      pure ES modules of web/js (scan frame parser, formatting, model), no browser.
#  web_dashboard: playwright-core drives Debian's chromium against the real `magnav serve`.
# Both need node; web_dashboard also needs web/node_modules (npm ci) and web/vendor
# (web/tools/vendor.sh), which tools/install-deps.sh provides.
find_program(MAGNAV_NODE node)
if(NOT MAGNAV_NODE)
  message(STATUS "tests/web: node not found, dashboard tests not registered")
  return()
endif()

add_test(NAME web_unit
  COMMAND ${MAGNAV_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/unit.test.mjs
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web_unit PROPERTIES LABELS "web" TIMEOUT 60)

add_test(NAME web_dashboard
  COMMAND ${MAGNAV_NODE} --test-reporter=tap ${CMAKE_CURRENT_SOURCE_DIR}/dashboard.test.mjs
          --magnav $<TARGET_FILE:magnav>
          --source ${PROJECT_SOURCE_DIR}
          --screenshot ${PROJECT_BINARY_DIR}/web/dashboard.png
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web_dashboard PROPERTIES LABELS "web;browser" TIMEOUT 1500 RUN_SERIAL TRUE)

#  web_mcap: an exported run (magnav demo --db, magnav export --mcap) read with @mcap/core, every
#            message validated against its schema and Foxglove's (ajv, @foxglove/schemas);
#            needs web/node_modules (npm ci).
add_test(NAME web_mcap
  COMMAND ${MAGNAV_NODE} --test-reporter=tap ${CMAKE_CURRENT_SOURCE_DIR}/mcap.test.mjs
          --magnav $<TARGET_FILE:magnav> --source ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web_mcap PROPERTIES LABELS "web" TIMEOUT 300)

#  web_foxglove: @foxglove/ws-protocol's client against a real `magnav serve` on /foxglove: both
#                subprotocols, every channel, every message valid against its advertised schema
#                and Foxglove's (ajv, @foxglove/schemas), time frames, the services' token rules.
add_test(NAME web_foxglove
  COMMAND ${MAGNAV_NODE} --test-reporter=tap ${CMAKE_CURRENT_SOURCE_DIR}/foxglove.test.mjs
          --magnav $<TARGET_FILE:magnav> --source ${PROJECT_SOURCE_DIR}
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web_foxglove PROPERTIES LABELS "web" TIMEOUT 600 RUN_SERIAL TRUE)

#  web_fleet: the fleet view (web/fleet.html) in chromium against a real Mosquitto (MQTT + WebSocket
#             listeners) and `magnav fleet-sim --robots 3`; E-STOP one and all, offline on a kill.
add_test(NAME web_fleet
  COMMAND ${MAGNAV_NODE} --test-reporter=tap ${CMAKE_CURRENT_SOURCE_DIR}/fleet.test.mjs
          --magnav $<TARGET_FILE:magnav> --source ${PROJECT_SOURCE_DIR}
          --screenshot ${PROJECT_BINARY_DIR}/web/fleet.png
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web_fleet PROPERTIES LABELS "web;browser;fleet" TIMEOUT 300 RUN_SERIAL TRUE)
#  web_data: the dashboard's data panels against a real `magnav serve` (issue 23 items 6-9): seed
#            and day on start, the runs table and its filters, Compare checked against the stored
#            samples, downloads that parse, route import (picker, drop, dedupe), run delete; who
#            drives a teach run, the day column, route export with the scenario and true path, a
#            route from another scenario marked and its run confirmed (409 without).
add_test(NAME web_data
  COMMAND ${MAGNAV_NODE} --test-reporter=tap ${CMAKE_CURRENT_SOURCE_DIR}/data.test.mjs
          --magnav $<TARGET_FILE:magnav>
          --source ${PROJECT_SOURCE_DIR}
          --screenshot ${PROJECT_BINARY_DIR}/web/data.png
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(web_data PROPERTIES LABELS "web;browser" TIMEOUT 1200 RUN_SERIAL TRUE)
