cmake_minimum_required(VERSION 3.8)
project(acls_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(std_msgs REQUIRED)

# Every .msg file in msg/ (re-run colcon build after adding one).
file(GLOB _acls_msg_files RELATIVE "${CMAKE_CURRENT_SOURCE_DIR}" CONFIGURE_DEPENDS "msg/*.msg")
list(SORT _acls_msg_files)

# rosidl also installs the .msg files to share/acls_msgs/msg/ (the recorder
# reads them for the MCAP ros2msg schemas).
rosidl_generate_interfaces(${PROJECT_NAME}
  ${_acls_msg_files}
  DEPENDENCIES builtin_interfaces std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
