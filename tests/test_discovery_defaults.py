"""The discovery defaults every quartercar process applies before rclpy.init (quartercar_common.discovery)."""
import xml.etree.ElementTree as ElementTree

from quartercar_common.discovery import FAST_DISCOVERY_PROFILE, discovery_defaults

NS = {"dds": "http://www.eprosima.com"}


def test_unset_gives_localhost_and_the_shipped_profile():
    environ = {}
    discovery_defaults(environ)
    assert environ == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                       "FASTRTPS_DEFAULT_PROFILES_FILE": FAST_DISCOVERY_PROFILE}


def test_the_profile_announces_every_half_second_and_changes_nothing_else():
    root = ElementTree.parse(FAST_DISCOVERY_PROFILE).getroot()
    participants = root.findall("dds:profiles/dds:participant", NS)
    assert len(participants) == 1 and participants[0].get("is_default_profile") == "true"
    config = participants[0].find("dds:rtps/dds:builtin/dds:discovery_config", NS)
    assert [child.tag.split("}")[1] for child in config] == ["leaseAnnouncement"]
    period = config.find("dds:leaseAnnouncement", NS)
    assert (int(period.find("dds:sec", NS).text), int(period.find("dds:nanosec", NS).text)) == (0, 500_000_000)


def test_the_users_own_choices_are_kept():
    for own in ({"FASTRTPS_DEFAULT_PROFILES_FILE": "/mine.xml"}, {"FASTDDS_DEFAULT_PROFILES_FILE": "/mine.xml"},
                {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}):
        environ = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", **own}
        discovery_defaults(environ)
        assert environ == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET", **own}
