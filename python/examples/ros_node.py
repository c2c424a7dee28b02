"""taskc serve in a ROS 2 node: each state message gets the skill's command back.

    ros2 run ... (with `taskc serve TASK --listen 7000` running, and a start sent first)
"""
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray

from taskc.serve import ServeClient


class SkillNode(Node):
    def __init__(self, client: ServeClient):
        super().__init__("taskc_skill")
        self.client, self.step = client, 0
        self.commands = self.create_publisher(Float64MultiArray, "skill/reference", 10)
        self.create_subscription(Float64MultiArray, "robot/state", self.on_state, 10)

    def on_state(self, message):
        reply = self.client.state(self.step, message.data)
        self.commands.publish(Float64MultiArray(data=reply["reference"]))
        self.step += 1
