"""Write a small ROS 1 bag of a robot's run along a known path, for tests/it/score.rs.

Usage: python write_run_bag.py OUT.bag

Written with the `rosbags` library (an independent writer): a coverage-like path on /plan
(nav_msgs/Path, frame map): 4 m along +x from (1, 1), an in-place turn to +y, 2 m along +y.
The robot (TF map->odom static at (1, 1), odom->base_link from /tf at 50 Hz, /odom in the odom
frame with its twist) drives the first leg `OFFSET` to the left of it at `SPEED`, stops at the
corner, turns, overshoots the new heading by `OVERSHOOT` and comes back, then drives the second
leg on the path. tracking_pid's target (/trajectory, tracking_pid/traj_point, at 10 Hz) runs
`AHEAD` in front of the robot on the first leg at its speed.

tests/it/score.rs holds the same constants and derives the metrics by hand.
"""

import math
import sys
from pathlib import Path

from rosbags.rosbag1 import Writer
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

T0 = 1_600_000_000_000_000_000
OFFSET = 0.03
SPEED = 0.4
AHEAD = 0.25
OVERSHOOT = 0.12
RATE = 50

TRAJ_POINT = """std_msgs/Float64 time
std_msgs/Int8 controller
geometry_msgs/PoseStamped pose
geometry_msgs/Twist velocity
geometry_msgs/Twist acceleration
"""


def main():
    out = Path(sys.argv[1])
    ts = get_typestore(Stores.ROS1_NOETIC)
    ts.register(get_types_from_msg(TRAJ_POINT, 'tracking_pid/msg/traj_point'))
    ts.register(get_types_from_msg('geometry_msgs/TransformStamped[] transforms',
                                   'tf2_msgs/msg/TFMessage'))
    T = ts.types
    Time = T['builtin_interfaces/msg/Time']
    Header = T['std_msgs/msg/Header']

    def header(ns, frame):
        return Header(seq=0, stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id=frame)

    def quat(yaw):
        return T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))

    def pose(x, y, yaw):
        return T['geometry_msgs/msg/Pose'](position=T['geometry_msgs/msg/Point'](x=x, y=y, z=0.0),
                                           orientation=quat(yaw))

    def vec(x, y, z):
        return T['geometry_msgs/msg/Vector3'](x=x, y=y, z=z)

    def twist(v, w):
        return T['geometry_msgs/msg/Twist'](linear=vec(v, 0.0, 0.0), angular=vec(0.0, 0.0, w))

    def tf(ns, parent, child, x, y, yaw):
        tr = T['geometry_msgs/msg/Transform'](translation=vec(x, y, 0.0), rotation=quat(yaw))
        return T['tf2_msgs/msg/TFMessage'](transforms=[T['geometry_msgs/msg/TransformStamped'](
            header=header(ns, parent), child_frame_id=child, transform=tr)])

    # The robot in the odom frame (odom's origin is map (1, 1)): (t [s], x, y, yaw, v, w).
    states = []
    leg1 = 4.0 / SPEED
    n1 = int(round(leg1 * RATE))
    for i in range(n1):
        t = i / RATE
        states.append((t, SPEED * t, OFFSET, 0.0, SPEED, 0.0))
    # At the corner (4, OFFSET): 2 s turning to pi/2 + OVERSHOOT, 1 s back, 5 s still.
    turn = math.pi / 2 + OVERSHOOT
    for i in range(8 * RATE):
        t = i / RATE
        if t < 2.0:
            yaw, w = turn * t / 2.0, turn / 2.0
        elif t < 3.0:
            yaw, w = turn - OVERSHOOT * (t - 2.0), -OVERSHOOT
        else:
            yaw, w = math.pi / 2, 0.0
        states.append((leg1 + t, 4.0, OFFSET, yaw, 0.0, w))
    leg2 = 2.0 / SPEED
    for i in range(int(round(leg2 * RATE)) + 1):
        t = i / RATE
        states.append((leg1 + 8.0 + t, 4.0, OFFSET + SPEED * t, math.pi / 2, SPEED, 0.0))

    with Writer(out) as w:
        plan = w.add_connection('/plan', 'nav_msgs/msg/Path', typestore=ts, latching=1)
        stat = w.add_connection('/tf_static', 'tf2_msgs/msg/TFMessage', typestore=ts, latching=1)
        dyn = w.add_connection('/tf', 'tf2_msgs/msg/TFMessage', typestore=ts)
        odom = w.add_connection('/odom', 'nav_msgs/msg/Odometry', typestore=ts)
        traj = w.add_connection('/trajectory', 'tracking_pid/msg/traj_point', typestore=ts)

        ps = T['geometry_msgs/msg/PoseStamped']
        corners = [(1.0, 1.0, 0.0), (5.0, 1.0, 0.0), (5.0, 1.0, math.pi / 2), (5.0, 3.0, math.pi / 2)]
        path = T['nav_msgs/msg/Path'](header=header(T0, 'map'),
                                     poses=[ps(header=header(T0, 'map'), pose=pose(*c)) for c in corners])
        w.write(plan, T0, ts.serialize_ros1(path, 'nav_msgs/msg/Path'))
        w.write(stat, T0, ts.serialize_ros1(tf(T0, 'map', 'odom', 1.0, 1.0, 0.0), 'tf2_msgs/msg/TFMessage'))

        Odometry = T['nav_msgs/msg/Odometry']
        pwc = T['geometry_msgs/msg/PoseWithCovariance']
        twc = T['geometry_msgs/msg/TwistWithCovariance']
        import numpy as np
        cov = np.zeros(36, dtype=np.float64)
        for (t, x, y, yaw, v, wz) in states:
            ns = T0 + 10**9 + int(round(t * 1e9))
            w.write(dyn, ns, ts.serialize_ros1(tf(ns, 'odom', 'base_link', x, y, yaw), 'tf2_msgs/msg/TFMessage'))
            msg = Odometry(header=header(ns, 'odom'), child_frame_id='base_link',
                           pose=pwc(pose=pose(x, y, yaw), covariance=cov),
                           twist=twc(twist=twist(v, wz), covariance=cov))
            w.write(odom, ns, ts.serialize_ros1(msg, 'nav_msgs/msg/Odometry'))

        TrajPoint = T['tracking_pid/msg/traj_point']
        for k in range(int(leg1 * 10)):
            t = k / 10
            ns = T0 + 10**9 + int(round(t * 1e9))
            target = TrajPoint(
                time=T['std_msgs/msg/Float64'](data=t), controller=T['std_msgs/msg/Int8'](data=0),
                pose=ps(header=header(ns, 'map'), pose=pose(1.0 + SPEED * t + AHEAD, 1.0, 0.0)),
                velocity=twist(SPEED, 0.0), acceleration=twist(0.0, 0.0))
            w.write(traj, ns, ts.serialize_ros1(target, 'tracking_pid/msg/traj_point'))


if __name__ == '__main__':
    main()
