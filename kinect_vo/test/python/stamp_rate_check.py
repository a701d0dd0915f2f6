#!/usr/bin/env python3
"""Rostest node: a topic's rate judged by its messages' header stamps (the sensor's or the data's clock), not by
when they arrive on a shared, loaded machine. Collects ~messages messages of ~topic (any type with a header) and
checks:
  - every stamp is non-zero and later than the one before (no frame answered twice, none out of order);
  - ~hz > 0: the median stamp interval is 1 / hz within ~tolerance (fraction), so consecutive messages are
    consecutive sensor frames; at most ~max_gap_fraction of the intervals exceed 1.5 periods (frames lost on the
    way; a busy machine may drop some, a broken pipeline drops most);
  - wall clock, generous (speed belongs in the benchmarks): the messages come within ~wall_timeout [s], i.e. at
    least ~min_wall_hz on average once the first one arrived.

Parameters: ~topic (string), ~hz (double [Hz], 0: only order and wall bound), ~tolerance (double [-], 0.1),
~max_gap_fraction (double [-], 0.5), ~messages (int, 90), ~min_wall_hz (double [Hz], 2.0), ~wait_time (double
[s, wall], 30: for the first message), ~allow_leading_zero_stamps (bool, false: messages stamped 0 before the
first stamped one, i.e. sent before simulated time started, are not counted)."""
import statistics
import sys
import threading
import time
import unittest

import rospy
import rostest
import rostopic


class StampRate(unittest.TestCase):
    def test_rate_by_stamps(self):
        topic = rospy.get_param("~topic")
        hz = float(rospy.get_param("~hz", 0.0))
        tolerance = float(rospy.get_param("~tolerance", 0.1))
        max_gap_fraction = float(rospy.get_param("~max_gap_fraction", 0.5))
        count = int(rospy.get_param("~messages", 90))
        min_wall_hz = float(rospy.get_param("~min_wall_hz", 2.0))
        wait_time = float(rospy.get_param("~wait_time", 30.0))
        allow_leading_zero = bool(rospy.get_param("~allow_leading_zero_stamps", False))

        lock = threading.Lock()
        stamps, first_wall, leading_zero = [], [], []

        def on_message(msg):
            with lock:
                if not first_wall:
                    first_wall.append(time.time())
                stamp = msg.header.stamp.to_sec()
                if allow_leading_zero and stamp == 0 and not stamps:
                    leading_zero.append(stamp)  # sent before the clock ran (e.g. a latched first message)
                elif len(stamps) < count:
                    stamps.append(stamp)

        msg_class, real_topic, _ = rostopic.get_topic_class(rospy.resolve_name(topic), blocking=False)
        deadline = time.time() + wait_time
        while msg_class is None and time.time() < deadline and not rospy.is_shutdown():
            time.sleep(0.2)
            msg_class, real_topic, _ = rostopic.get_topic_class(rospy.resolve_name(topic), blocking=False)
        self.assertIsNotNone(msg_class, f"nobody publishes {topic} within {wait_time:g} s")
        rospy.Subscriber(real_topic, msg_class, on_message, queue_size=200)
        while time.time() < deadline and not rospy.is_shutdown():
            with lock:
                if first_wall:
                    break
            time.sleep(0.05)
        with lock:
            self.assertTrue(first_wall, f"no message on {topic} within {wait_time:g} s")
            start = first_wall[0]
        wall_budget = count / min_wall_hz
        while time.time() < start + wall_budget and not rospy.is_shutdown():
            with lock:
                if len(stamps) >= count:
                    break
            time.sleep(0.05)
        with lock:
            got = list(stamps)
        self.assertEqual(len(got), count, f"{topic}: only {len(got)} of {count} messages in {wall_budget:g} s "
                                          f"of wall time (less than {min_wall_hz:g} Hz)")
        self.assertTrue(all(s > 0 for s in got), f"{topic}: messages without a stamp")
        intervals = [b - a for a, b in zip(got, got[1:])]
        backwards = [i for i, d in enumerate(intervals) if d <= 0]
        self.assertFalse(backwards, f"{topic}: stamps not increasing at messages {backwards[:5]}")
        if hz <= 0:
            return
        period = 1.0 / hz
        median = statistics.median(intervals)
        gaps = sum(1 for d in intervals if d > 1.5 * period)
        rospy.loginfo("%s: %d messages, median stamp interval %.2f ms (%.2f Hz), %d gaps over 1.5 periods",
                      topic, len(got), 1000 * median, 1.0 / median, gaps)
        self.assertLessEqual(abs(1.0 / median - hz), tolerance * hz,
                             f"{topic}: {1.0 / median:.2f} Hz by stamps, expected {hz:g} +- {100 * tolerance:g} %")
        self.assertLessEqual(gaps, max_gap_fraction * len(intervals),
                             f"{topic}: {gaps} of {len(intervals)} intervals longer than 1.5 periods")


if __name__ == "__main__":
    rospy.init_node("stamp_rate_check", anonymous=True)
    rostest.rosrun("kinect_vo", "stamp_rate_check", StampRate, sys.argv)
