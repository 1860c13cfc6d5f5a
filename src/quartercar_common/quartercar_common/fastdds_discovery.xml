<?xml version="1.0" encoding="UTF-8" ?>
<!-- quartercar's default Fast DDS participant profile (discovery.fast_announcements_by_default).
     One change only: the participant announces itself every 0.5 s instead of every 3 s. Processes started
     together often learn of each other only at a periodic announcement (docs/performance.md, session 10).
     Transports, ROS_AUTOMATIC_DISCOVERY_RANGE and the 20 s lease stay rmw_fastrtps's.
     Your own FASTRTPS_DEFAULT_PROFILES_FILE (or FASTDDS_DEFAULT_PROFILES_FILE) replaces this file. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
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
