<?xml version="1.0" encoding="UTF-8" ?>
<!-- quartercar's default Fast DDS participant profile (node_support.fast_discovery_by_default).
     Only the announcement period changes: 0.5 s instead of 3 s. Processes started together (simulate
     starts four) often miss each other's first announcements and then wait for the next periodic one.
     Everything else, including ROS_AUTOMATIC_DISCOVERY_RANGE, is rmw_fastrtps's as usual.
     Your own FASTRTPS_DEFAULT_PROFILES_FILE or FASTDDS_DEFAULT_PROFILES_FILE replaces this file. -->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <participant profile_name="quartercar_discovery" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>500000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
  </profiles>
</dds>
