cmake_minimum_required(VERSION 3.8)
project(tbtl_bringup NONE)

find_package(ament_cmake REQUIRED)

# The system's parameter file and launch file (the usual ROS layout: a bringup package owns them).
install(DIRECTORY config launch DESTINATION share/${PROJECT_NAME})

ament_package()
