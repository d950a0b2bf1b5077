cmake_minimum_required(VERSION 3.8)
project(hsehv_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(action_msgs REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/AxisVibration.msg"
  "msg/CarState.msg"
  "msg/Design.msg"
  "msg/GuideForce.msg"
  "msg/GuideSensors.msg"
  "msg/OptimiseProgress.msg"
  "msg/RideDiagnostics.msg"
  "msg/RideQuality.msg"
  "msg/ShoeExcitation.msg"
  "srv/AnalyseBag.srv"
  "srv/Evaluate.srv"
  "srv/Identify.srv"
  "srv/Optimise.srv"
  "action/Optimise.action"
  DEPENDENCIES std_msgs action_msgs
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
