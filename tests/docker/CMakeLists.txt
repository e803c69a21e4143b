add_test(NAME docker_static_checks
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_docker.sh ${PROJECT_SOURCE_DIR} $<TARGET_FILE:magnav>)
set_tests_properties(docker_static_checks PROPERTIES LABELS docker)
# The checks can fail: a fixture that breaks them.
add_test(NAME docker_static_checks_detect_errors
  COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_docker.sh ${CMAKE_CURRENT_SOURCE_DIR}/broken_fixture $<TARGET_FILE:magnav>)
set_tests_properties(docker_static_checks_detect_errors PROPERTIES LABELS docker WILL_FAIL TRUE)
