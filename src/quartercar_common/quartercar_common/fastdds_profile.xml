<?xml version="1.0" encoding="UTF-8" ?>
<!-- quartercar's default Fast DDS profile (discovery.fastdds_profile_by_default). Three changes only
     (measured in docs/performance.md):
     - the participant announces itself every 0.5 s instead of every 3 s: processes started together
       often learn of each other only at a periodic announcement;
     - a reliable writer sends its heartbeat every 0.1 s instead of every 3 s. With the loop's deep
       histories a 1 kHz publisher stalled 1-2 ms about every 0.75 s, when its readers acknowledged a
       heartbeat: our reading is that the writer then works through every sample since the previous
       acknowledgement while the publishing thread waits, so acknowledgements come more often;
     - a reliable writer ignores a reader's negative acknowledgement of a sample for 10 ms after sending it,
       instead of 0 s: with 0, each sample sent to each reader in another process wakes the writer's event
       thread once; with 10 ms, once per 10 ms at most. A sample really lost is resent at the next
       acknowledgement exchange (the heartbeat above) instead.
     Transports, ROS_AUTOMATIC_DISCOVERY_RANGE, the 20 s lease and every QoS ROS sets stay rmw_fastrtps's.
     Your own FASTRTPS_DEFAULT_PROFILES_FILE (or FASTDDS_DEFAULT_PROFILES_FILE) replaces this file. -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="quartercar_participant" is_default_profile="true">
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
    <data_writer profile_name="quartercar_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
        <nackSupressionDuration>
          <sec>0</sec>
          <nanosec>10000000</nanosec>
        </nackSupressionDuration>
      </times>
    </data_writer>
  </profiles>
</dds>
