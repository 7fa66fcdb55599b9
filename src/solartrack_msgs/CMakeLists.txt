cmake_minimum_required(VERSION 3.8)
project(solartrack_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

# Listed explicitly, as rosidl expects; test/infra checks that every msg/*.msg is listed here.
set(msg_files
  "msg/ControllerState.msg"
  "msg/Energy.msg"
  "msg/SunReference.msg"
  "msg/SupervisorMode.msg"
  "msg/TrackingMetrics.msg"
  "msg/WindSpeed.msg"
)
set(srv_files
  "srv/Goto.srv"
  "srv/SetMode.srv"
)

rosidl_generate_interfaces(${PROJECT_NAME}
  ${msg_files}
  ${srv_files}
  DEPENDENCIES std_msgs
)

# Work around a defect of the ROS 2 Jazzy wheels on PyPI (no effect on a regular install).
#
# The imported targets `<pkg>::<pkg>__rosidl_generator_py` exported by the wheels carry the
# include directories of the machine that built the wheels (/opt/python/cp311-cp311/...), which
# do not exist here, so the generated Python extension fails to configure. For every such target
# whose include directories do not all exist, replace them with the include directories of the
# interpreter and NumPy we build against. Include directories are evaluated at generate time, so
# rewriting them after rosidl_generate_interfaces() is in time.
get_property(_solartrack_imported DIRECTORY PROPERTY IMPORTED_TARGETS)
set(_solartrack_broken_targets "")
foreach(_target IN LISTS _solartrack_imported)
  if(_target MATCHES "__rosidl_generator_py$")
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(_dirs)
      foreach(_dir IN LISTS _dirs)
        if(NOT _dir MATCHES "^\\$<" AND NOT EXISTS "${_dir}")
          list(APPEND _solartrack_broken_targets ${_target})
          break()
        endif()
      endforeach()
    endif()
  endif()
endforeach()
if(_solartrack_broken_targets)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development NumPy)
  list(REMOVE_DUPLICATES _solartrack_broken_targets)
  foreach(_target IN LISTS _solartrack_broken_targets)
    set_target_properties(${_target} PROPERTIES
      INTERFACE_INCLUDE_DIRECTORIES "${Python3_INCLUDE_DIRS};${Python3_NumPy_INCLUDE_DIRS}")
  endforeach()
  message(STATUS "solartrack_msgs: rewrote the include directories of the imported targets "
    "${_solartrack_broken_targets} (PyPI wheel defect) to ${Python3_INCLUDE_DIRS};"
    "${Python3_NumPy_INCLUDE_DIRS}")
endif()

ament_export_dependencies(rosidl_default_runtime)
ament_package()
