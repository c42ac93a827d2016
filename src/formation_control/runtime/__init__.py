"""The paper's platform as processes: an upper computer (the fleet controller) and one
lower computer per robot, exchanging state and wheel commands at 20 Hz over Zenoh in
ROS 2's wire format (rmw_zenoh's keys, attachments and CDR payloads).

Modules: :mod:`.wire` (keys, attachments, messages), :mod:`.transport` (Zenoh and
in-process buses), :mod:`.clock`, :mod:`.robot` and :mod:`.controller` (the nodes),
:mod:`.recorder` (a run from what crossed the network), :mod:`.local` (everything in
one process), :mod:`.process` (a node as a process), :mod:`.launch` (the whole system).
Needs the ``runtime`` extra (eclipse-zenoh, rosbags).
"""
