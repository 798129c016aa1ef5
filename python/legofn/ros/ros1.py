"""The ROS 1 transport of `legofn ros` (rospy): PointCloud2 in, LiveRun in the middle, messages
out. Everything else lives in legofn.ros.live, so a ROS 2 node is this file again with rclpy.

Topics: /legofn/odometry (nav_msgs/Odometry, every scan), /legofn/path (nav_msgs/Path, latched,
after each keyframe or loop optimisation), /legofn/map (sensor_msgs/PointCloud2, latched, <= 1
Hz), /legofn/loops (visualization_msgs/MarkerArray, latched), TF map -> the cloud's frame, and
the service /legofn/save (std_srvs/Trigger).
"""

from __future__ import annotations

import time

import numpy as np

from legofn.errors import LegofnError
from legofn.io import rotation_to_quaternion
from legofn.ros import import_rospy
from legofn.ros.live import LiveRun, Scan

MAP_FRAME = "map"
ODOMETRY_TOPIC = "/legofn/odometry"
PATH_TOPIC = "/legofn/path"
MAP_TOPIC = "/legofn/map"
LOOPS_TOPIC = "/legofn/loops"
SAVE_SERVICE = "/legofn/save"
DEFAULT_LIDAR_FRAME = "lidar"  # for clouds whose header has no frame_id


def nav_msgs_types():
    """(Odometry, Path). Debian's python3-nav-msgs drags in 140 MB of Boost headers, so when it
    is absent the classes are generated with genpy from rosbags' copy of the definitions: the
    same text, hence the same md5sum, so every ROS 1 subscriber accepts them."""
    try:
        from nav_msgs.msg import Odometry, Path

        return Odometry, Path
    except ImportError:
        pass
    import genpy.dynamic
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC)
    types = []
    for name in ("Odometry", "Path"):
        text, _ = store.generate_msgdef(f"nav_msgs/msg/{name}", ros_version=1)
        types.append(genpy.dynamic.generate_dynamic(f"nav_msgs/{name}", text)[f"nav_msgs/{name}"])
    return tuple(types)


class Ros1Outputs:
    """live.Outputs over rospy publishers."""

    def __init__(self, rospy):
        from geometry_msgs.msg import Point, Pose, PoseStamped, Quaternion, TransformStamped
        from sensor_msgs.msg import PointCloud2, PointField
        from std_msgs.msg import Header
        from tf2_msgs.msg import TFMessage
        from visualization_msgs.msg import Marker, MarkerArray

        Odometry, Path = nav_msgs_types()
        self._rospy = rospy
        self._m = dict(
            Point=Point,
            Pose=Pose,
            PoseStamped=PoseStamped,
            Quaternion=Quaternion,
            TransformStamped=TransformStamped,
            PointCloud2=PointCloud2,
            PointField=PointField,
            Header=Header,
            TFMessage=TFMessage,
            Marker=Marker,
            MarkerArray=MarkerArray,
            Odometry=Odometry,
            Path=Path,
        )
        pub = rospy.Publisher
        self._odometry = pub(ODOMETRY_TOPIC, Odometry, queue_size=100)
        self._tf = pub("/tf", TFMessage, queue_size=100)
        self._path = pub(PATH_TOPIC, Path, queue_size=1, latch=True)
        self._map = pub(MAP_TOPIC, PointCloud2, queue_size=1, latch=True)
        self._loops = pub(LOOPS_TOPIC, MarkerArray, queue_size=1, latch=True)
        self.last_stamp = None

    def wanted(self, name: str) -> bool:
        publisher = {"path": self._path, "map": self._map, "loops": self._loops}[name]
        return publisher.get_num_connections() > 0

    def _poses(self, T: np.ndarray) -> list:
        """geometry_msgs/Pose of each of (M, 4, 4) poses."""
        T = np.asarray(T, dtype=float).reshape(-1, 4, 4)
        Pose, Point, Quaternion = self._m["Pose"], self._m["Point"], self._m["Quaternion"]
        rows = np.hstack([T[:, :3, 3], rotation_to_quaternion(T[:, :3, :3])]).tolist()
        return [Pose(Point(*r[:3]), Quaternion(*r[3:])) for r in rows]

    def _header(self, stamp=None):
        """A map-frame header, stamped like the latest scan unless told otherwise."""
        if stamp is None:
            stamp = self.last_stamp if self.last_stamp is not None else self._rospy.Time()
        return self._m["Header"](stamp=stamp, frame_id=MAP_FRAME)

    def odometry(self, scan: Scan, T: np.ndarray) -> None:
        if self._rospy.is_shutdown():
            return
        m = self._m
        self.last_stamp = scan.stamp
        odom = m["Odometry"](header=self._header(scan.stamp), child_frame_id=scan.frame_id)
        odom.pose.pose = pose = self._poses(T)[0]
        tf = m["TransformStamped"](header=self._header(scan.stamp), child_frame_id=scan.frame_id)
        tf.transform.translation.x = pose.position.x
        tf.transform.translation.y = pose.position.y
        tf.transform.translation.z = pose.position.z
        tf.transform.rotation = pose.orientation
        self._odometry.publish(odom)
        self._tf.publish(m["TFMessage"](transforms=[tf]))

    def path(self, stamps_s: np.ndarray, poses: np.ndarray) -> None:
        if self._rospy.is_shutdown():
            return
        m, Time = self._m, self._rospy.Time
        msg = m["Path"](header=self._header())
        for t, pose in zip(stamps_s, self._poses(poses), strict=False):
            h = m["Header"](stamp=Time.from_sec(float(t)), frame_id=MAP_FRAME)
            msg.poses.append(m["PoseStamped"](header=h, pose=pose))
        self._path.publish(msg)

    def map(self, points: np.ndarray) -> None:
        if self._rospy.is_shutdown():
            return
        m = self._m
        F = m["PointField"]
        fields = [F(name=n, offset=4 * i, datatype=F.FLOAT32, count=1) for i, n in enumerate("xyz")]
        points = np.ascontiguousarray(points, dtype="<f4")
        msg = m["PointCloud2"](
            header=self._header(),
            height=1,
            width=len(points),
            fields=fields,
            is_bigendian=False,
            point_step=12,
            row_step=12 * len(points),
            data=points.tobytes(),
            is_dense=True,
        )
        self._map.publish(msg)

    def loops(self, segments: np.ndarray) -> None:
        if self._rospy.is_shutdown():
            return
        m = self._m
        Marker = m["Marker"]
        marker = Marker(header=self._header(), ns="loops", id=0, type=Marker.LINE_LIST)
        marker.action = Marker.ADD if len(segments) else Marker.DELETE
        marker.pose.orientation.w = 1.0
        marker.scale.x = 0.15  # line width, m
        marker.color.r, marker.color.g, marker.color.b, marker.color.a = 1.0, 0.2, 0.2, 1.0
        marker.points = [m["Point"](*map(float, p)) for p in np.reshape(segments, (-1, 3))]
        self._loops.publish(m["MarkerArray"](markers=[marker]))


def run_node(
    make_pipeline, options, topic: str, auto_frames: int, queue_size: int, report: bool = True
):
    """Runs the node until ROS shuts it down (Ctrl-C, rosnode kill); writes the run folder.
    Returns (LiveRun, summary or None)."""
    rospy = import_rospy()
    import rosgraph

    if not rosgraph.is_master_online():
        raise LegofnError(
            f"no ROS master at {rosgraph.get_master_uri()}: start `roscore` or set ROS_MASTER_URI"
        )
    from sensor_msgs.msg import PointCloud2
    from std_srvs.srv import Trigger, TriggerResponse

    rospy.init_node("legofn")
    outputs = Ros1Outputs(rospy)
    live = LiveRun(
        make_pipeline,
        options,
        outputs,
        topic=rospy.resolve_name(topic),
        log=rospy.loginfo,
        warn=rospy.logwarn,
        queue_size=queue_size,
        auto_frames=auto_frames,
        report=report,
        on_fatal=lambda reason: rospy.signal_shutdown(reason),
    )
    live.start()

    def on_cloud(msg) -> None:
        received_s = time.perf_counter()
        stamp = msg.header.stamp
        if stamp.is_zero():  # some drivers leave it empty
            stamp = rospy.Time.now()
        live.submit(
            Scan(
                cloud=msg,
                # As the bag loader computes it, so a played bag gives `legofn run`'s input.
                stamp_s=stamp.secs + stamp.nsecs * 1e-9,
                frame_id=msg.header.frame_id or DEFAULT_LIDAR_FRAME,
                received_s=received_s,
                stamp=stamp,
            )
        )

    def on_save(_request):
        ok, message = live.save()
        return TriggerResponse(success=ok, message=message)

    rospy.Subscriber(topic, PointCloud2, on_cloud, queue_size=10, buff_size=1 << 26)
    rospy.Service(SAVE_SERVICE, Trigger, on_save)
    rospy.loginfo(f"legofn: listening on {rospy.resolve_name(topic)}, run folder {options.out_dir}")
    rospy.spin()
    return live, live.close()
