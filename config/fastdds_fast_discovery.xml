<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS profile for quick discovery between processes on one machine (tests, the
  demo). With the defaults, the first message between two fresh processes took about
  2.5 s here; ten initial announcements 50 ms apart and a 200 ms announcement period
  bring that to about 0.3-0.5 s. Select it with
  FASTRTPS_DEFAULT_PROFILES_FILE=<this file>; it changes nothing else.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="latent_control_fast_discovery" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration>
            <sec>10</sec>
          </leaseDuration>
          <leaseAnnouncement>
            <sec>0</sec>
            <nanosec>200000000</nanosec>
          </leaseAnnouncement>
          <initialAnnouncements>
            <count>10</count>
            <period>
              <sec>0</sec>
              <nanosec>50000000</nanosec>
            </period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
</profiles>
