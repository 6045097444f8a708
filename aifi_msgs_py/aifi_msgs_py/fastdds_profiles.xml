<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS defaults for every Aifi process (aifi_msgs_py.env.confine_dds points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless the user set it).

  A RELIABLE reader that missed a sample on the way (a burst into a process on a
  loaded machine) asks for it again only when the writer's next heartbeat comes;
  Fast DDS sends one every 3 s by default, longer than a whole lockstep run of 20
  simulated seconds takes here. Every 100 ms, a gap is filled while the writer's
  history still holds the sample. ROS QoS (reliability, durability, depth) still
  comes from each publisher, as rmw_fastrtps applies it over this profile.
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <data_writer profile_name="aifi_default_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
