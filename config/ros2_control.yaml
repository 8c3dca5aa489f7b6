# A standard effort-controlled differential drive under ros2_control, and our controller on it.
#
# The robot: a joint_state_broadcaster publishes every joint on /joint_states, in its own
# order, casters included; an effort_controllers/JointGroupEffortController named
# effort_controller takes std_msgs/Float64MultiArray on /effort_controller/commands, one
# effort per joint in *its* joints order (here left first, as many configs list them).
# The controller reads the wheels by name, decides the sides by name (as
# diff_drive_controller does) and sends its torques in that order. Use it with your robot
# (your joint names here) and two remaps:
#   ros2 run asrc_ros asrc_controller --ros-args --params-file config/ros2_control.yaml \
#     -r joint_states:=/joint_states -r wheel_torques:=/effort_controller/commands
# ros2 launch asrc_ros asrc_sim.launch.py ros2_control:=true runs our simulator as such a
# robot (the asrc_simulator section) against it.
/**/asrc_controller:
  ros__parameters:
    joints: [left_wheel_joint, right_wheel_joint]    # the effort controller's joints, in order
    right_wheel_names: [right_wheel_joint]
    left_wheel_names: [left_wheel_joint]
/**/asrc_simulator:
  ros__parameters:
    command_joints: [left_wheel_joint, right_wheel_joint]
    joint_state_names: [caster_swivel_joint, left_wheel_joint, caster_wheel_joint,
                        right_wheel_joint]
