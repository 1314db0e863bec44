# The ROS 2 wheels from PyPI export *__rosidl_generator_py targets whose include
# directories name the machine that built the wheels (/opt/python/...), which CMake rejects.
# Keep the directories that exist here and add this interpreter's Python and NumPy headers;
# on a regular Jazzy install every directory exists and only the headers are added.
find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
get_property(imported_targets DIRECTORY PROPERTY IMPORTED_TARGETS)
foreach(target IN LISTS imported_targets)
  if(target MATCHES "__rosidl_generator_py$")
    get_target_property(include_dirs ${target} INTERFACE_INCLUDE_DIRECTORIES)
    set(existing_dirs "")
    foreach(dir IN LISTS include_dirs)
      if(EXISTS "${dir}")
        list(APPEND existing_dirs "${dir}")
      endif()
    endforeach()
    list(APPEND existing_dirs ${Python3_INCLUDE_DIRS} ${Python3_NumPy_INCLUDE_DIRS})
    set_target_properties(${target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${existing_dirs}")
  endif()
endforeach()
