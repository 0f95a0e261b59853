# fix_wheel_include_dirs.cmake -- see the comment in ../CMakeLists.txt.
#
# Must be included after the find_package() calls (imported targets are
# directory-scoped) and in the same directory.  It only touches imported
# targets named *__rosidl_generator_py whose INTERFACE_INCLUDE_DIRECTORIES
# contain a directory that does not exist; on a normal ROS install there are
# none, so it changes nothing.
if(CMAKE_VERSION VERSION_LESS 3.21)
  return()  # IMPORTED_TARGETS directory property needs 3.21
endif()

get_property(_fwi_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(_fwi_t IN LISTS _fwi_targets)
  if(NOT _fwi_t MATCHES "__rosidl_generator_py$")
    continue()
  endif()
  get_target_property(_fwi_dirs ${_fwi_t} INTERFACE_INCLUDE_DIRECTORIES)
  if(NOT _fwi_dirs)
    continue()
  endif()
  set(_fwi_keep "")
  set(_fwi_dropped FALSE)
  foreach(_fwi_d IN LISTS _fwi_dirs)
    if(_fwi_d MATCHES "^\\$<" OR EXISTS "${_fwi_d}")
      list(APPEND _fwi_keep "${_fwi_d}")   # generator expressions kept as is
    else()
      set(_fwi_dropped TRUE)
    endif()
  endforeach()
  if(_fwi_dropped)
    # Python3_* are set by rosidl_generator_py's find_package(Python3 ... NumPy).
    foreach(_fwi_d IN LISTS Python3_INCLUDE_DIRS Python3_NumPy_INCLUDE_DIRS)
      if(EXISTS "${_fwi_d}")
        list(APPEND _fwi_keep "${_fwi_d}")
      endif()
    endforeach()
    list(REMOVE_DUPLICATES _fwi_keep)
    set_target_properties(${_fwi_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_fwi_keep}")
    message(STATUS "${PROJECT_NAME}: fixed wheel include dirs of ${_fwi_t}")
  endif()
endforeach()
unset(_fwi_targets)
unset(_fwi_keep)
unset(_fwi_dirs)
unset(_fwi_dropped)
