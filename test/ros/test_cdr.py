"""The hand-written CDR codecs agree with rclpy's (de)serialisation of the standard types."""

from __future__ import annotations

import numpy as np
import pytest

pytestmark = pytest.mark.ros


@pytest.mark.parametrize("names,sizes,frame", [
    ((), (3, 0, 0), ""), (("clutch1", "clutch2"), (0, 0, 2), "ab"), (("throttle",), (1, 0, 0), "xyz"),
    (tuple("abcdefghijklmno"), (15, 15, 15), "vehicle"), ((), (0, 0, 0), ""),
    (("engine", "engine_mean"), (0, 2, 2), ""),
])
def test_joint_state_roundtrip(names, sizes, frame):
    from rclpy.serialization import deserialize_message, serialize_message
    from sensor_msgs.msg import JointState

    from dct_mount_sim.ros import cdr

    rng = np.random.default_rng(len(names) + sum(sizes))
    arrays = [rng.standard_normal(s) for s in sizes]
    arrays[0][:1] = [np.nextafter(1.0, 2.0)] if sizes[0] else []
    ns = 987_654_321_012
    data = cdr.JointStateCodec(names, sizes, frame).encode(ns, *arrays)
    msg = deserialize_message(data, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(ns, 10**9)
    assert msg.header.frame_id == frame and list(msg.name) == list(names)
    for field, a in zip(("position", "velocity", "effort"), arrays, strict=True):
        assert np.array_equal(np.array(getattr(msg, field)).view(np.int64), a.view(np.int64))
    # and our decoder reads rclpy's serialisation
    ref = JointState()
    ref.header.stamp.sec, ref.header.stamp.nanosec = divmod(ns, 10**9)
    ref.header.frame_id, ref.name = frame, list(names)
    ref.position, ref.velocity, ref.effort = (a.tolist() for a in arrays)
    stamp, got_names, *got = cdr.decode_joint_state(serialize_message(ref))
    assert stamp == ns and got_names == list(names)
    for g, a in zip(got, arrays, strict=True):
        assert np.array_equal(g, a)


def test_stamped_codecs():
    from geometry_msgs.msg import AccelStamped, Vector3Stamped, WrenchStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message
    from rosgraph_msgs.msg import Clock

    from dct_mount_sim.ros import cdr

    rng = np.random.default_rng(3)
    v = rng.standard_normal(3)
    m = deserialize_message(cdr.StampedCodec("vehicle", 3).encode(1_500_000_000, v), Vector3Stamped)
    assert m.header.frame_id == "vehicle" and (m.header.stamp.sec, m.header.stamp.nanosec) == (1, 500_000_000)
    assert [m.vector.x, m.vector.y, m.vector.z] == v.tolist()
    v = rng.standard_normal(6)
    for cls, get in ((WrenchStamped, lambda m: [m.wrench.force.x, m.wrench.torque.z]),
                     (AccelStamped, lambda m: [m.accel.linear.x, m.accel.angular.z])):
        m = deserialize_message(cdr.StampedCodec("vehicle", 6).encode(5, v), cls)
        assert get(m) == [v[0], v[5]]
    v = rng.standard_normal(cdr.ODOM_DOUBLES)
    m = deserialize_message(cdr.StampedCodec("odom", cdr.ODOM_DOUBLES, ("vehicle",)).encode(7, v), Odometry)
    assert m.child_frame_id == "vehicle" and m.header.frame_id == "odom"
    assert m.pose.pose.position.x == v[0] and m.pose.pose.orientation.w == v[6]
    assert m.pose.covariance[35] == v[42] and m.twist.twist.linear.x == v[43] and m.twist.covariance[35] == v[-1]
    c = deserialize_message(cdr.encode_clock(3_000_000_007), Clock)
    assert (c.clock.sec, c.clock.nanosec) == (3, 7)
    assert cdr.decode_stamp(cdr.encode_clock(3_000_000_007)) == 3_000_000_007


def test_fast_decode_only_accepts_its_own_layout():
    from dct_mount_sim.ros import cdr

    c = cdr.JointStateCodec(("clutch1", "clutch2"), (0, 0, 2))
    v = np.array([1.5, -2.25])
    ns, got = c.decode_fast(c.encode(42, (), (), v), 2)
    assert ns == 42 and np.array_equal(got, v)
    other = cdr.JointStateCodec(("c1", "c2"), (0, 0, 2)).encode(42, (), (), v)
    assert c.decode_fast(other, 2) is None
    assert cdr.JointStateCodec((), (3, 0, 0)).decode_fast(cdr.JointStateCodec((), (2, 0, 0)).encode(1, v), 0) is None


def test_port_codec_writes_the_vector_in_its_field():
    from dct_mount_sim.ros import cdr

    v = np.array([0.25, -3.0, 7.5])
    pos = cdr.PortCodec((), "position", 3)
    eff = cdr.PortCodec(("a", "b", "c"), "effort", 3)
    assert pos.encode_vector(11, v) == cdr.JointStateCodec((), (3, 0, 0)).encode(11, v)
    assert eff.encode_vector(11, v) == cdr.JointStateCodec(("a", "b", "c"), (0, 0, 3)).encode(11, (), (), v)
    for codec in (pos, eff):
        ns, got = codec.decode_vector(codec.encode_vector(11, v))
        assert ns == 11 and np.array_equal(got, v)
    assert eff.decode_vector(pos.encode_vector(11, v)) is None


def test_recorder_feed_is_a_uint8_multi_array_of_its_entries():
    """The feed message is the CDR rclpy writes for a std_msgs/UInt8MultiArray with those bytes;
    decoding gives back every (topic, bytes) entry in order; malformed messages raise ValueError."""
    from rclpy.serialization import serialize_message
    from std_msgs.msg import UInt8MultiArray

    from dct_mount_sim.ros import cdr

    entries = [("/vehicle/jerk", bytes(range(40))), ("/mount/left/wrench", b"\x00\x01\x00\x00" * 3),
               ("/vehicle/jerk", b""), ("/x" * 100, b"\xff" * 1000)]
    data = cdr.encode_feed(cdr.feed_entry(cdr.feed_entry_prefix(t), d) for t, d in entries)
    payload = b"".join(bytes([len(t)]) + t.encode() + len(d).to_bytes(4, "little") + d for t, d in entries)
    assert data == serialize_message(UInt8MultiArray(data=payload))
    assert cdr.decode_feed(data) == entries
    assert cdr.decode_feed(data + b"\x00" * (-len(data) % 4)) == entries  # as taken: padded to 4 bytes
    assert cdr.decode_feed(cdr.encode_feed([])) == []
    for bad in (data[:-1], data[:10], data + b"\x00" * 4, serialize_message(UInt8MultiArray(data=b"\x05/abc"))):
        with pytest.raises(ValueError, match="recorder feed"):
            cdr.decode_feed(bad)
    with pytest.raises(ValueError, match="topic name"):
        cdr.feed_entry_prefix("/" + "a" * 300)


def test_feed_block_builds_the_entries_of_a_burst_at_once():
    """FeedBlock.encode of m messages = m feed entries of the codec's own encode, byte for byte
    (JointState with empty and non-empty arrays, Stamped types, NaN and signed zeros kept)."""
    from dct_mount_sim.ros import cdr

    rng = np.random.default_rng(3)
    m = 7
    ns = np.array([0, 1, 999_999_999, 1_000_000_000, 2_000_000_001, 17 * 10**9 + 5, 10**12])
    prefix = cdr.feed_entry_prefix("/some/topic")
    js = cdr.JointStateCodec(("engine", "engine_mean"), (0, 2, 2), "f")
    vel, eff = rng.standard_normal((m, 2)), rng.standard_normal((m, 2))
    eff[2, 1], vel[3, 0] = np.nan, -0.0
    want = b"".join(cdr.feed_entry(prefix, js.encode(int(t), (), v, e)) for t, v, e in zip(ns, vel, eff, strict=True))
    assert cdr.FeedBlock(prefix, js).encode(ns, vel, eff) == want
    st = cdr.StampedCodec("vehicle", cdr.ODOM_DOUBLES, ("odom",))
    vals = rng.standard_normal((m, cdr.ODOM_DOUBLES))
    want = b"".join(cdr.feed_entry(prefix, st.encode(int(t), v)) for t, v in zip(ns, vals, strict=True))
    assert cdr.FeedBlock(prefix, st).encode(ns, vals) == want
    assert [t for t, _d in cdr.decode_feed(cdr.encode_feed([want]))] == ["/some/topic"] * m
    with pytest.raises(ValueError, match="2 value blocks expected"):
        cdr.FeedBlock(prefix, js).encode(ns, vel)
    t = np.array([0.0, 0.0015, 1.0000000005, 2.5e-10, 3.141592653589793])
    assert list(cdr.physical_ns_array(t)) == [int(round(float(x) * 1e9)) for x in t]
