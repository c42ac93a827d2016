"""The paper's platform as processes: an upper computer (the fleet controller) and one
lower computer per robot, exchanging state and wheel commands at 20 Hz over Zenoh in
ROS 2's wire format (rmw_zenoh's keys, attachments and CDR payloads), or over rclpy.

Modules: :mod:`.wire` (keys, attachments, messages), :mod:`.transport` (Zenoh and
in-process buses), :mod:`.ros2_bus` (the same over rclpy, for DDS users),
:mod:`.clock`, :mod:`.robot` and :mod:`.controller` (the nodes), :mod:`.recorder` (a
run from what crossed the network), :mod:`.local` (everything in one process),
:mod:`.process` (a node as a process), :mod:`.launch` (the whole system). Needs the
``runtime`` extra (eclipse-zenoh, rosbags); ``--transport ros2`` the ``ros2`` extra.
"""
