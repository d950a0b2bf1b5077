cmake_minimum_required(VERSION 3.8)
project(hsehv_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AxisVibration.msg"
  "msg/CarState.msg"
  "msg/Design.msg"
  "msg/OptimiseProgress.msg"
  "msg/RideQuality.msg"
  "msg/ShoeExcitation.msg"
  "srv/AnalyseBag.srv"
  "srv/Evaluate.srv"
  "srv/Optimise.srv"
  DEPENDENCIES std_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
