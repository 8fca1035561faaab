"""`ros2 run uhlm_ros sim_node`, emulated: the executable starts and publishes (time-bounded).

usage: python ros2_run_check.py PREFIX [--timeout S]

Finds uhlm_ros through the ament index (AMENT_PREFIX_PATH, as a sourced workspace sets it) as
`ros2 run` does, checks that it is PREFIX, starts PREFIX/lib/uhlm_ros/sim_node in this process's
ROS_DOMAIN_ID, offers it what it waits for in lockstep (a scan subscriber, a cmd_vel publisher)
and waits for one LaserScan on /scan. Then SIGINT. Exit 0 on a scan within the timeout, else 1.
"""
import argparse
import os
import signal
import subprocess
import sys
import time


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument('prefix')
    p.add_argument('--timeout', type=float, default=60.0)
    args = p.parse_args()
    from ament_index_python.packages import get_package_prefix
    prefix = get_package_prefix('uhlm_ros')
    if os.path.realpath(prefix) != os.path.realpath(args.prefix):
        print('ros2_run_check: the ament index gives %s, not %s' % (prefix, args.prefix))
        return 1
    exe = os.path.join(prefix, 'lib', 'uhlm_ros', 'sim_node')
    import rclpy
    from geometry_msgs.msg import Twist
    from sensor_msgs.msg import LaserScan

    rclpy.init(args=[])
    node = rclpy.create_node('ros2_run_check')
    scans = []
    node.create_subscription(LaserScan, '/scan', scans.append, 10)
    node.create_publisher(Twist, '/cmd_vel', 10)
    t0 = time.monotonic()
    proc = subprocess.Popen([exe], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            start_new_session=True)
    try:
        while not scans and proc.poll() is None and time.monotonic() - t0 < args.timeout:
            rclpy.spin_once(node, timeout_sec=0.1)
        ok = bool(scans)
        print('ros2_run_check: %s (domain %s): %s after %.1f s' % (
            exe, os.environ.get('ROS_DOMAIN_ID', '0'),
            '%d beams on /scan' % len(scans[0].ranges) if ok else 'no scan',
            time.monotonic() - t0))
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        out = proc.stdout.read()
        node.destroy_node()
        rclpy.try_shutdown()
    print('ros2_run_check: sim_node exited with %s' % proc.returncode)
    if not ok:
        print(out)
    return 0 if ok else 1


if __name__ == '__main__':
    sys.exit(main())
