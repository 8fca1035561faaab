"""The DDS environment of every process of the graph: localhost only, UDPv4 only, no /dev/shm.

Why Fast DDS mapped /dev/shm under ``FASTDDS_BUILTIN_TRANSPORTS=UDPv4`` (measured with
Fast DDS 2.14.5 / rmw_fastrtps of Jazzy): with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``,
rmw_fastrtps sets the participant's transports itself, which overrides both that variable and
any default XML profile, and its localhost set includes the shared-memory transport
(``/dev/shm/fastrtps_<guid>``, ``fastrtps_port<N>`` and ``sem.fastrtps_port<N>_mutex``, left
behind by a killed process). Under ``SYSTEM_DEFAULT`` rmw leaves the transports to Fast DDS,
which honours the profile below: UDPv4 on 127.0.0.1 only. Same isolation, nothing in /dev/shm,
and it interoperates with LOCALHOST processes (a user's ``ros2 topic echo``) over UDP.

Free of rclpy: it must run before rclpy is initialised (the environment is read then).
"""
import os

UDP_PROFILE = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                           'fastdds_udp_localhost.xml')
KEEP = 'UHLM_KEEP_DDS_ENV'      # set to 1 to leave the DDS environment exactly as given


def udp_localhost(env):
    """``env`` (a dict, changed in place and returned) switched to UDPv4 on localhost only.

    Applied when discovery is LOCALHOST (or unset) and the user set no Fast DDS profile file;
    any other explicit choice (SUBNET, OFF, a profile of one's own, UHLM_KEEP_DDS_ENV=1) is kept.
    """
    if env.get(KEEP, '') == '1' or env.get('FASTRTPS_DEFAULT_PROFILES_FILE'):
        return env
    if env.get('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST') not in ('LOCALHOST', ''):
        return env
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'SYSTEM_DEFAULT'
    env['FASTRTPS_DEFAULT_PROFILES_FILE'] = UDP_PROFILE
    env.pop('FASTDDS_BUILTIN_TRANSPORTS', None)   # the profile's transports, not the builtins
    return env
