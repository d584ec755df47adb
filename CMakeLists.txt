cmake_minimum_required(VERSION 3.0.2)
project(handover)

find_package(catkin REQUIRED COMPONENTS dynamic_reconfigure geometry_msgs message_generation std_msgs)

catkin_python_setup()

# The executables' `#!/usr/bin/env python3` must find the interpreter configured here (the venv's).
get_filename_component(${PROJECT_NAME}_PYTHON_BIN ${PYTHON_EXECUTABLE} DIRECTORY)
catkin_add_env_hooks(50.${PROJECT_NAME}_python SHELLS sh DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/env-hooks)

add_message_files(FILES BoundingBox3DStamped.msg Keypoints2D.msg PersonGeometry.msg PoseStampedTyped.msg)
generate_messages(DEPENDENCIES geometry_msgs std_msgs)

# Live tuning: each node's .cfg takes its defaults from config/handover.yaml (cfg/yaml_defaults.py),
# so the generated files are rebuilt when the YAML changes.
set(HANDOVER_CFGS cfg/PandaMotion.cfg cfg/PosePlanner.cfg)
generate_dynamic_reconfigure_options(${HANDOVER_CFGS})
foreach(cfg ${HANDOVER_CFGS})
  get_filename_component(cfg_name ${cfg} NAME_WE)
  add_custom_command(
    OUTPUT ${CATKIN_DEVEL_PREFIX}/include/${PROJECT_NAME}/${cfg_name}Config.h
    APPEND DEPENDS ${PROJECT_SOURCE_DIR}/config/${PROJECT_NAME}.yaml ${PROJECT_SOURCE_DIR}/cfg/yaml_defaults.py
  )
endforeach()

catkin_package(CATKIN_DEPENDS dynamic_reconfigure geometry_msgs message_runtime std_msgs)

# The executables in nodes/ (no .py suffix); catkin wraps them in the devel space so that they run
# with the interpreter the workspace was configured with (the venv's, see scripts/setup.sh); the
# env hook above does that for the install space.
catkin_install_python(
  PROGRAMS
    nodes/bench_graph
    nodes/bench_perception
    nodes/bench_planning
    nodes/bounding_box_compute
    nodes/check_inputs
    nodes/demo
    nodes/experiments
    nodes/fake_robot_pc
    nodes/fault_filter
    nodes/franka_guard
    nodes/fsm
    nodes/make_scene_bag
    nodes/mediapipe
    nodes/object_extractor
    nodes/occlusion
    nodes/panda_motion
    nodes/perceive_frames
    nodes/perception_overlay
    nodes/pose_planner
    nodes/realsense
    nodes/rgbd_to_bag
    nodes/replay_bag
    nodes/sim_controller
    nodes/static_frames
    nodes/timer
  DESTINATION ${CATKIN_PACKAGE_BIN_DESTINATION}
)

# Installed as files from where the source space's entries lead: scripts/setup.sh's source space
# is a folder of links to the repository, which install() would copy as links.
foreach(entry config data launch rviz)
  get_filename_component(real ${PROJECT_SOURCE_DIR}/${entry} REALPATH)
  #catkin_lint: ignore_once external_directory (the repository's folder the link leads to)
  install(DIRECTORY ${real}/ DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/${entry})
endforeach()
get_filename_component(real ${PROJECT_SOURCE_DIR}/package.xml REALPATH)
#catkin_lint: ignore_once env_var (DESTDIR, as CMake's own install rules honour it)
install(CODE "file(REMOVE \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CATKIN_PACKAGE_SHARE_DESTINATION}/package.xml\")")
install(FILES ${real} DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION})

# Run-time files that scripts/setup.sh makes outside the source tree and passes in: the MediaPipe
# hand bundles (found under the package's models/), and the name shim that gives the Panda meshes
# the package name their URDF uses (example-robot-data, installed beside this package).
set(${PROJECT_NAME}_HAND_BUNDLES "" CACHE STRING "the MediaPipe hand bundles to install (a list)")
set(${PROJECT_NAME}_PANDA_SHIM "" CACHE PATH "the example-robot-data name shim to install")
if(${PROJECT_NAME}_HAND_BUNDLES)
  install(FILES ${${PROJECT_NAME}_HAND_BUNDLES} DESTINATION ${CATKIN_PACKAGE_SHARE_DESTINATION}/models)
endif()
if(${PROJECT_NAME}_PANDA_SHIM)
  install(DIRECTORY ${${PROJECT_NAME}_PANDA_SHIM} DESTINATION ${CATKIN_GLOBAL_SHARE_DESTINATION} USE_SOURCE_PERMISSIONS)
endif()

if(CATKIN_ENABLE_TESTING)
  find_package(rostest REQUIRED)
  file(GLOB HANDOVER_GRAPH_TESTS RELATIVE ${PROJECT_SOURCE_DIR} test/graph/*.test)
  foreach(graph_test ${HANDOVER_GRAPH_TESTS})
    add_rostest(${graph_test})
  endforeach()
endif()
