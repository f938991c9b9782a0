"""Write small bags of every format covtune-bag reads, with known values, for tests/bags.rs.

Usage: python write_bags.py OUT_DIR

Writers: the `rosbags` library (rosbag1 Writer with none/bz2/lz4 chunks; rosbag2 Writer with
the sqlite3 and mcap storage plugins), and, for the MCAP variants rosbags cannot write (lz4
chunks, messages outside chunks, `ros1` message encoding), the `mcap` package's Writer, with
the messages serialised by rosbags. An MCAP without a summary section is rosbags' zstd MCAP cut
after its DataEnd record and closed with an empty footer, as a recorder that stops writing the
summary would leave it. A rosbag2 SQLite bag from before Jazzy (no message_definitions table)
is the sqlite3 bag with that table dropped.

The values are formulas of the message number i; tests/bags.rs computes the same formulas in
the same order of operations, so floats compare exactly.
"""

import math
import shutil
import sqlite3
import struct
import sys
from pathlib import Path

from mcap.writer import CompressionType, Writer as McapWriter
from rosbags.rosbag1 import Writer as Writer1
from rosbags.rosbag2 import StoragePlugin, Writer as Writer2
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

# Record times: wall-clock-like, from 2023-11-14 22:13:20 UTC.
T0 = 1_700_000_000_000_000_000
MS = 1_000_000

MIXED = """# Every kind of field covtune-bag decodes.
int32 ANSWER=42
string WORD=with # inside
string label
float64[3] triple
bool flag
int8 small
uint16 medium
int64 big
float32 ratio
uint8[] blob
geometry_msgs/Point[] points
"""


def stores():
    ros1 = get_typestore(Stores.ROS1_NOETIC)
    ros2 = get_typestore(Stores.ROS2_HUMBLE)
    for ts in (ros1, ros2):
        ts.register(get_types_from_msg(MIXED, 'covtune_test/msg/Mixed'))
        if 'tf2_msgs/msg/TFMessage' not in ts.types:
            # rosbags' Noetic store lacks tf2_msgs; its definition is this one line.
            ts.register(get_types_from_msg('geometry_msgs/TransformStamped[] transforms',
                                           'tf2_msgs/msg/TFMessage'))
    return ros1, ros2


def stamp(ts, ns):
    """A header stamp of the store's kind (ROS 1 time / ROS 2 builtin_interfaces/Time)."""
    t = ts.types['builtin_interfaces/msg/Time']
    return t(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def header(ts, ns, frame):
    h = ts.types['std_msgs/msg/Header']
    if 'seq' in h.__dataclass_fields__:
        return h(seq=7, stamp=stamp(ts, ns), frame_id=frame)
    return h(stamp=stamp(ts, ns), frame_id=frame)


def quat(ts, yaw):
    q = ts.types['geometry_msgs/msg/Quaternion']
    return q(x=0.0, y=0.0, z=math.sin(yaw / 2.0), w=math.cos(yaw / 2.0))


def vec3(ts, x, y, z):
    return ts.types['geometry_msgs/msg/Vector3'](x=x, y=y, z=z)


def point(ts, x, y, z):
    return ts.types['geometry_msgs/msg/Point'](x=x, y=y, z=z)


def twist(ts, i):
    t = ts.types['geometry_msgs/msg/Twist']
    return t(linear=vec3(ts, 0.1 * i, 0.0, 0.0), angular=vec3(ts, 0.0, 0.0, -0.05 * i))


def pose(ts, x, y, yaw):
    return ts.types['geometry_msgs/msg/Pose'](position=point(ts, x, y, 0.0), orientation=quat(ts, yaw))


def messages(ts):
    """(topic, type, [(record time ns, message)]) of every test topic."""
    import numpy as np

    out = []
    out.append(('/cmd_vel', 'geometry_msgs/msg/Twist',
                [(T0 + i * 100 * MS, twist(ts, i)) for i in range(10)]))

    ts_t = ts.types['geometry_msgs/msg/TwistStamped']
    out.append(('/cmd_vel_stamped', 'geometry_msgs/msg/TwistStamped',
                [(T0 + i * 100 * MS + 20 * MS,
                  ts_t(header=header(ts, T0 + i * 100 * MS - 250 * MS, 'base_link'), twist=twist(ts, i)))
                 for i in range(10)]))

    odom_t = ts.types['nav_msgs/msg/Odometry']
    pwc = ts.types['geometry_msgs/msg/PoseWithCovariance']
    twc = ts.types['geometry_msgs/msg/TwistWithCovariance']
    odom = []
    for i in range(5):
        cov = np.array([float(k) for k in range(36)], dtype=np.float64)
        odom.append((T0 + i * 200 * MS + 5 * MS, odom_t(
            header=header(ts, T0 + i * 200 * MS, 'odom'),
            child_frame_id='base_link',
            pose=pwc(pose=pose(ts, i * 1.5, -i * 0.25, 0.3 * i - 0.5), covariance=cov),
            twist=twc(twist=twist(ts, i), covariance=cov),
        )))
    out.append(('/odom', 'nav_msgs/msg/Odometry', odom))

    js_t = ts.types['sensor_msgs/msg/JointState']
    # Written newest first: the reader must put them back in time order.
    js = [(T0 + i * 300 * MS, js_t(
        header=header(ts, T0 + i * 300 * MS, ''),
        name=['wheel_left_joint', 'wheel_right_joint'],
        position=np.array([float(i), -float(i)], dtype=np.float64),
        velocity=np.array([0.5 * i, 0.25], dtype=np.float64),
        effort=np.array([], dtype=np.float64),
    )) for i in reversed(range(3))]
    out.append(('/joint_states', 'sensor_msgs/msg/JointState', js))

    tfm = ts.types['tf2_msgs/msg/TFMessage']
    tfs = ts.types['geometry_msgs/msg/TransformStamped']
    tr = ts.types['geometry_msgs/msg/Transform']
    static = [(T0, tfm(transforms=[tfs(
        header=header(ts, T0, 'map'), child_frame_id='odom',
        transform=tr(translation=vec3(ts, 1.0, 2.0, 0.0), rotation=quat(ts, 0.5))),
    ]))]
    out.append(('/tf_static', 'tf2_msgs/msg/TFMessage', static))
    dyn = [(T0 + i * 100 * MS + 50 * MS, tfm(transforms=[tfs(
        header=header(ts, T0 + i * 100 * MS + 40 * MS, 'odom'), child_frame_id='base_link',
        transform=tr(translation=vec3(ts, 0.1 * i, 0.0, 0.0), rotation=quat(ts, 0.1 * i))),
    ])) for i in range(6)]
    out.append(('/tf', 'tf2_msgs/msg/TFMessage', dyn))

    path_t = ts.types['nav_msgs/msg/Path']
    ps_t = ts.types['geometry_msgs/msg/PoseStamped']
    paths = []
    for k, n in enumerate((3, 4)):
        paths.append((T0 + k * 500 * MS + 1 * MS, path_t(
            header=header(ts, T0 + k * 500 * MS, 'map'),
            poses=[ps_t(header=header(ts, T0, 'map'), pose=pose(ts, j + 0.5 * k, 2.0 * j, 0.25 * j))
                   for j in range(n)],
        )))
    out.append(('/plan', 'nav_msgs/msg/Path', paths))

    mixed_t = ts.types['covtune_test/msg/Mixed']
    mixed = [(T0 + i * 1000 * MS + 7 * MS, mixed_t(
        label=f'sample {i}',
        triple=np.array([i + 0.5, -1.0, 1e300], dtype=np.float64),
        flag=i % 2 == 1,
        small=-100 + i,
        medium=65535 - i,
        big=-(2**62) + i,
        ratio=np.float32(0.1 * i),
        blob=np.array([i, 255, 0], dtype=np.uint8),
        points=[point(ts, float(j), float(i), -1.0) for j in range(i)],
    )) for i in range(3)]
    out.append(('/mixed', 'covtune_test/msg/Mixed', mixed))
    return out


def write_ros1(path, ts, compression):
    w = Writer1(path)
    if compression:
        w.set_compression(compression)
    # Small chunks: several per bag, so messages of a topic span chunks.
    w.chunk_threshold = 600
    with w:
        for topic, ty, msgs in messages(ts):
            conn = w.add_connection(topic, ty, typestore=ts, latching=1 if topic == '/tf_static' else 0)
            for t, m in msgs:
                w.write(conn, t, ts.serialize_ros1(m, ty))


def write_ros2(path, ts, plugin, compression=None):
    w = Writer2(path, version=9, storage_plugin=plugin)
    if compression:
        w.set_compression(*compression)
    with w:
        for topic, ty, msgs in messages(ts):
            conn = w.add_connection(topic, ty, typestore=ts)
            for t, m in msgs:
                w.write(conn, t, ts.serialize_cdr(m, ty))


def write_mcap(path, ts, compression, ros1=False, chunked=True):
    """An MCAP by the `mcap` package: cdr + ros2msg, or ros1 + ros1msg."""
    with open(path, 'wb') as f:
        w = McapWriter(f, compression=compression, use_chunking=chunked, chunk_size=1024)
        w.start(profile='ros1' if ros1 else 'ros2', library='covtune-bag tests')
        for topic, ty, msgs in messages(ts):
            if ros1:
                text, _ = ts.generate_msgdef(ty, ros_version=1)
                name = ty.replace('/msg/', '/')
                sid = w.register_schema(name=name, encoding='ros1msg', data=text.encode())
                cid = w.register_channel(topic=topic, message_encoding='ros1', schema_id=sid)
            else:
                text, _ = ts.generate_msgdef(ty, ros_version=2)
                sid = w.register_schema(name=ty, encoding='ros2msg', data=text.encode())
                cid = w.register_channel(topic=topic, message_encoding='cdr', schema_id=sid)
            for t, m in msgs:
                data = ts.serialize_ros1(m, ty) if ros1 else ts.serialize_cdr(m, ty)
                w.add_message(channel_id=cid, log_time=t, publish_time=t, data=data)
        w.finish()


def strip_summary(src, dst):
    """Copies an MCAP up to and including its DataEnd record, then an empty footer."""
    data = Path(src).read_bytes()
    pos = 8
    while True:
        op = data[pos]
        (length,) = struct.unpack_from('<Q', data, pos + 1)
        pos += 9 + length
        if op == 0x0F:
            break
    footer = struct.pack('<QQI', 0, 0, 0)
    out = data[:pos] + bytes([0x02]) + struct.pack('<Q', len(footer)) + footer + data[:8]
    Path(dst).write_bytes(out)


def main():
    out = Path(sys.argv[1])
    out.mkdir(parents=True, exist_ok=True)
    ros1, ros2 = stores()
    write_ros1(out / 'ros1_none.bag', ros1, None)
    write_ros1(out / 'ros1_bz2.bag', ros1, Writer1.CompressionFormat.BZ2)
    write_ros1(out / 'ros1_lz4.bag', ros1, Writer1.CompressionFormat.LZ4)
    write_ros2(out / 'ros2_sqlite', ros2, StoragePlugin.SQLITE3)
    write_ros2(out / 'ros2_sqlite_zstd_messages', ros2, StoragePlugin.SQLITE3,
               (CompressionMode.MESSAGE, CompressionFormat.ZSTD))
    # Before Jazzy: no message definitions in the database.
    shutil.copytree(out / 'ros2_sqlite', out / 'ros2_sqlite_humble')
    db = sqlite3.connect(out / 'ros2_sqlite_humble' / 'ros2_sqlite.db3')
    db.execute('DROP TABLE message_definitions')
    db.commit()
    db.close()
    write_ros2(out / 'ros2_mcap', ros2, StoragePlugin.MCAP)
    write_ros2(out / 'ros2_mcap_zstd', ros2, StoragePlugin.MCAP,
               (CompressionMode.STORAGE, CompressionFormat.ZSTD))
    write_mcap(out / 'lz4.mcap', ros2, CompressionType.LZ4)
    write_mcap(out / 'zstd.mcap', ros2, CompressionType.ZSTD)
    write_mcap(out / 'none.mcap', ros2, CompressionType.NONE)
    write_mcap(out / 'unchunked.mcap', ros2, CompressionType.NONE, chunked=False)
    write_mcap(out / 'ros1.mcap', ros1, CompressionType.LZ4, ros1=True)
    strip_summary(out / 'ros2_mcap_zstd' / 'ros2_mcap_zstd.mcap', out / 'no_summary.mcap')


if __name__ == '__main__':
    main()
