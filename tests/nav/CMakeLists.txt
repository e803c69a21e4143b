# Navigation core tests. The localizer's tests live in localizer/ (see the note in nav/localizer.h).
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/localizer/CMakeLists.txt)
  add_subdirectory(localizer)
endif()
