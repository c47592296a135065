"""ROS 1 and ROS 2 bags -> :class:`~ingest.parser.importers.mapping.Streams`, via ``rosbags`` (no ROS install).

Two kinds of messages are read:

- ``geometry_msgs/PoseStamped`` (any topic): a pose stream named by the topic (``/giver/right_hand``),
  at the header's time stamps;
- ``tf2_msgs/TFMessage`` on ``/tf`` and ``/tf_static``: a pose stream per ``child_frame_id``, as given in
  its parent frame (record world-frame transforms, or map only frames whose parent is the world);
  ``/tf_static`` transforms hold for the whole recording.

All streams are put on one time base, the time stamps of the stream with the most messages: the
others are interpolated linearly (positions; quaternions normalised), and are lost (NaN) outside
their own first and last message and across gaps longer than ``MAX_GAP`` seconds. Times are seconds
from the first frame.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ingest.formats import FormatError
from ingest.parser.importers.mapping import Streams

__all__ = ["MAX_GAP", "read", "resample", "write_poses"]

#: s; a stream with no message for longer than this is lost in between.
MAX_GAP = 0.25
_POSE = "geometry_msgs/msg/PoseStamped"
_TF = "tf2_msgs/msg/TFMessage"


def _stamp(header: object, fallback: int) -> float:
    s = getattr(header, "stamp", None)
    if s is None:
        return fallback * 1e-9
    t = float(s.sec) + 1e-9 * float(s.nanosec)
    return t if t > 0 else fallback * 1e-9


def resample(base: np.ndarray, t: np.ndarray, values: np.ndarray, max_gap: float = MAX_GAP) -> np.ndarray:
    """Values sampled at times ``t`` interpolated linearly at times ``base``; NaN outside and across gaps.

    Parameters
    ----------
    base : ndarray, shape (M,)
    t : ndarray, shape (N,)
        Increasing.
    values : ndarray, shape (N, C)
    max_gap : float
        Seconds.

    Returns
    -------
    ndarray, shape (M, C)

    Examples
    --------
    >>> import numpy as np
    >>> resample(np.array([0.0, 0.05, 0.5, 2.0]), np.array([0.0, 0.1, 1.0]), np.array([[0.0], [1.0], [2.0]])).ravel().tolist()
    [0.0, 0.5, nan, nan]
    """
    out = np.full((base.size, values.shape[1]), np.nan)
    if t.size == 0:
        return out
    if t.size == 1:
        out[np.abs(base - t[0]) <= 1e-9] = values[0]
        return out
    for c in range(values.shape[1]):
        out[:, c] = np.interp(base, t, values[:, c])
    j = np.clip(np.searchsorted(t, base, side="right"), 1, t.size - 1)
    gap = t[j] - t[j - 1]
    bad = (base < t[0] - 1e-9) | (base > t[-1] + 1e-9) | (gap > max_gap)
    out[bad] = np.nan
    return out


def read(inputs: list[str | Path]) -> Streams:
    """Read a bag's poses (PoseStamped topics, tf and tf_static frames) on one time base.

    Parameters
    ----------
    inputs : list of str or Path
        One bag: a ROS 2 bag directory, or a ROS 1 ``.bag`` file.

    Returns
    -------
    Streams
        ``poses`` (x, y, z, qx, qy, qz, qw) and ``time`` (seconds from the first frame).

    Raises
    ------
    ingest.formats.FormatError
        Not one bag, unreadable, or no pose in it.

    Notes
    -----
    O(messages + frames * streams).

    Examples
    --------
    >>> import numpy as np, pathlib, tempfile
    >>> bag = pathlib.Path(tempfile.mkdtemp()) / "demo"
    >>> t = np.arange(5) / 10
    >>> write_poses(bag, t, {"/rod": np.tile([0, 0, 0.8, 0, 0, 0, 1.0], (5, 1))}, tf={"giver_hand": np.tile(
    ...     [0.1, 0, 0.8, 0, 0, 0, 1.0], (5, 1))})
    >>> s = read([bag])
    >>> sorted(s.poses), s.time.round(3).tolist()
    (['/rod', 'giver_hand'], [0.0, 0.1, 0.2, 0.3, 0.4])
    """
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    if len(inputs) != 1:
        raise FormatError("", f"the rosbag importer reads one bag, got {len(inputs)}")
    path = Path(inputs[0])
    series: dict[str, list[tuple[float, list[float]]]] = {}
    static: dict[str, list[float]] = {}
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            conns = [c for c in reader.connections if c.msgtype in (_POSE, _TF)]
            for conn, ts, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                if conn.msgtype == _POSE:
                    p, q = msg.pose.position, msg.pose.orientation
                    series.setdefault(conn.topic, []).append((_stamp(msg.header, ts), [p.x, p.y, p.z, q.x, q.y, q.z, q.w]))
                    continue
                for tr in msg.transforms:
                    v, q = tr.transform.translation, tr.transform.rotation
                    row = [v.x, v.y, v.z, q.x, q.y, q.z, q.w]
                    if conn.topic == "/tf_static":
                        static[tr.child_frame_id] = row
                    else:
                        series.setdefault(tr.child_frame_id, []).append((_stamp(tr.header, ts), row))
    except FormatError:
        raise
    except Exception as exc:  # noqa: BLE001 - rosbags raises its own errors for unreadable bags
        raise FormatError("", f"{path.name}: not a readable ROS bag: {exc}") from None
    if not series:
        raise FormatError("", f"{path.name}: no geometry_msgs/PoseStamped topic and no /tf frame in the bag")
    base_name = max(series, key=lambda k: len(series[k]))
    base = np.array(sorted(t for t, _ in series[base_name]))
    poses: dict[str, np.ndarray] = {}
    for name, rows in series.items():
        rows.sort(key=lambda r: r[0])
        t = np.array([r[0] for r in rows])
        v = np.array([r[1] for r in rows], dtype=float)
        keep = np.r_[True, np.diff(t) > 0]
        arr = resample(base, t[keep], v[keep])
        norm = np.linalg.norm(arr[:, 3:], axis=1, keepdims=True)
        arr[:, 3:] = arr[:, 3:] / np.where(norm > 0, norm, 1.0)
        poses[name] = arr
    for name, row in static.items():
        poses.setdefault(name, np.tile(np.array(row, dtype=float), (base.size, 1)))
    return Streams(time=base - base[0], poses=poses, time_unit="s", source=path.name)


def write_poses(path: str | Path, t: np.ndarray, topics: dict[str, np.ndarray], tf: dict[str, np.ndarray] | None = None,
                ros1: bool = False) -> None:
    """Write poses to a bag (for fixtures and round trips): PoseStamped topics and /tf frames.

    Parameters
    ----------
    path : str or Path
        A ROS 2 bag directory to create, or a ROS 1 ``.bag`` file (``ros1``).
    t : ndarray, shape (N,)
        Seconds.
    topics : dict of str to ndarray, shape (N, 7)
        Topic -> poses (x, y, z, qx, qy, qz, qw); rows with NaN are not written (lost).
    tf : dict of str to ndarray, shape (N, 7), optional
        Child frame -> poses in frame ``world``, on ``/tf``.
    ros1 : bool

    Notes
    -----
    O(N * streams). Uses ``rosbags``' writers and typestore; the fixtures of
    ``tests/ingest/parser/importers`` are made by it from a simulated demonstration.
    """
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    if _TF not in ts.types:  # ROS 1's store lacks tf2_msgs: its one-field definition
        from rosbags.typesys import get_types_from_msg

        ts.register(get_types_from_msg("geometry_msgs/TransformStamped[] transforms", _TF))
    T = ts.types
    Header, Time = T["std_msgs/msg/Header"], T["builtin_interfaces/msg/Time"]
    Pose, Point, Quat = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/Point"], T["geometry_msgs/msg/Quaternion"]
    PoseStamped, TFMessage = T[_POSE], T[_TF]
    TransformStamped, Transform, Vec = (T["geometry_msgs/msg/TransformStamped"], T["geometry_msgs/msg/Transform"],
                                        T["geometry_msgs/msg/Vector3"])

    def header(sec: float, frame: str, seq: int) -> object:
        stamp = Time(sec=int(sec), nanosec=int(round((sec - int(sec)) * 1e9)))
        return Header(seq=seq, stamp=stamp, frame_id=frame) if ros1 else Header(stamp=stamp, frame_id=frame)

    t0 = 1_700_000_000.0  # bag times are absolute; readers count from the first frame
    if ros1:
        from rosbags.rosbag1 import Writer as Writer1

        writer: object = Writer1(Path(path))
    else:
        from rosbags.rosbag2 import Writer as Writer2

        writer = Writer2(Path(path), version=8)
    with writer as w:  # type: ignore[attr-defined]
        conns = {name: w.add_connection(name, _POSE, typestore=ts) for name in topics}
        tf_conn = w.add_connection("/tf", _TF, typestore=ts) if tf else None
        ser = ts.serialize_ros1 if ros1 else ts.serialize_cdr
        for i, ti in enumerate(np.asarray(t, dtype=float)):
            stamp_ns = int(round((t0 + ti) * 1e9))
            for name, arr in topics.items():
                r = arr[i]
                if np.isnan(r).any():
                    continue
                msg = PoseStamped(header=header(t0 + ti, "world", i),
                                  pose=Pose(position=Point(x=r[0], y=r[1], z=r[2]), orientation=Quat(x=r[3], y=r[4], z=r[5], w=r[6])))
                w.write(conns[name], stamp_ns, ser(msg, _POSE))
            if tf and tf_conn is not None:
                trs = [TransformStamped(header=header(t0 + ti, "world", i), child_frame_id=frame,
                                        transform=Transform(translation=Vec(x=r[0], y=r[1], z=r[2]),
                                                            rotation=Quat(x=r[3], y=r[4], z=r[5], w=r[6])))
                       for frame, arr in tf.items() if not np.isnan(r := arr[i]).any()]
                if trs:
                    w.write(tf_conn, stamp_ns, ser(TFMessage(transforms=trs), _TF))
