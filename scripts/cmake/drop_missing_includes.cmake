# Passed as -DCMAKE_PROJECT_INCLUDE=<this file> when building interface packages against the
# ROS 2 pip wheels (scripts/build_interfaces.sh, tests/test_colcon.py).
#
# The wheels' exported CMake targets (e.g. share/<pkg>/cmake/*__rosidl_generator_pyExport.cmake)
# hard-code include directories of the machine that built them, such as
# /opt/python/cp311-cp311/include/python3.11, and CMake refuses to generate when an imported
# target names a directory that does not exist. This file, included right after project(),
# defers a call to the end of the top-level directory that drops every non-existent entry
# from INTERFACE_INCLUDE_DIRECTORIES of the imported targets found there. The generated
# Python extensions still get the right Python/NumPy headers: rosidl_generator_py adds this
# machine's Python3_INCLUDE_DIRS and Python3_NumPy_INCLUDE_DIRS itself.
# On a real ROS 2 install nothing is missing and this file changes nothing.
cmake_minimum_required(VERSION 3.19)  # cmake_language(DEFER)

function(_archie_drop_missing_includes)
  get_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_kept "")
    set(_dropped FALSE)
    foreach(_dir IN LISTS _dirs)
      # Keep generator expressions and existing directories; drop missing absolute paths.
      if(_dir MATCHES "^\\$<" OR NOT IS_ABSOLUTE "${_dir}" OR EXISTS "${_dir}")
        list(APPEND _kept "${_dir}")
      else()
        set(_dropped TRUE)
      endif()
    endforeach()
    if(_dropped)
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
    endif()
  endforeach()
endfunction()

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _archie_drop_missing_includes)
endif()
