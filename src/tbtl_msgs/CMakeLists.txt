cmake_minimum_required(VERSION 3.8)
project(tbtl_msgs)

find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(std_msgs REQUIRED)
find_package(builtin_interfaces REQUIRED)

rosidl_generate_interfaces(${PROJECT_NAME}
  "msg/ArmState.msg"
  "msg/TaskSpec.msg"
  "msg/PolicyWeights.msg"
  "msg/EpisodeResult.msg"
  "msg/LearningProgress.msg"
  "srv/ResetTask.srv"
  "srv/SetPolicy.srv"
  "srv/SaveLatentSkills.srv"
  "srv/LoadLatentSkills.srv"
  "srv/DescribeLatentSkills.srv"
  "srv/ContextualPolicy.srv"
  "srv/AddToLibrary.srv"
  "action/RunEpisode.action"
  "action/Learn.action"
  DEPENDENCIES std_msgs builtin_interfaces
)

ament_export_dependencies(rosidl_default_runtime)
ament_package()
