cmake_minimum_required(VERSION 3.0.2)
project(social_active_perception)

# Only what the .msg files use is needed at build time; the rest are run-time (exec) dependencies.
find_package(catkin REQUIRED COMPONENTS
  message_generation
  std_msgs
  geometry_msgs
)

# Must come before generate_messages(): installs src/social_active_perception via setup.py.
catkin_python_setup()

add_message_files(FILES
  DetectedPeople.msg
  PolicyDecision.msg
  SimPerson.msg
  SimPeople.msg
)
add_service_files(FILES
  ResetSim.srv
  Teleport.srv
  StepSim.srv
)
generate_messages(DEPENDENCIES std_msgs geometry_msgs)

catkin_package(
  CATKIN_DEPENDS message_runtime std_msgs geometry_msgs
)

# Every executable in scripts/ (entry points, a few lines each) is installed with a rewritten shebang.
file(GLOB SAP_SCRIPTS RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/scripts/*)
list(FILTER SAP_SCRIPTS EXCLUDE REGEX "\\.(md|txt)$")
catkin_install_python(PROGRAMS ${SAP_SCRIPTS}
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION})

install(DIRECTORY launch config rviz worlds models
  DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

if(CATKIN_ENABLE_TESTING)
  # ROS Noetic ships CMake configs for rostest and roslaunch; Debian 12's ROS 1 packages do not.
  # `make test` runs the same .test files directly with rostest, so both paths execute them.
  find_package(rostest QUIET)
  if(rostest_FOUND)
    file(GLOB SAP_ROSTESTS RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/test/integration/*.test)
    foreach(T ${SAP_ROSTESTS})
      add_rostest(${T})
    endforeach()
  else()
    message(STATUS "rostest CMake config not found: rostests run through `make test` only")
  endif()
  find_package(roslaunch QUIET)
  if(roslaunch_FOUND)
    roslaunch_add_file_check(launch)
  endif()
  # test/unit is pytest (run by `make unit`): it needs no catkin registration.
endif()
