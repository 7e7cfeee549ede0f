<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Writer timing for the lockstep graph (Fast DDS 2.14, rmw_fastrtps_cpp). The launcher points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless the caller sets it. It changes no QoS policy
  (reliability, durability and depth stay those of acm_vehicle_model.protocol.contract) and
  no transport (FASTDDS_BUILTIN_TRANSPORTS=SHM still decides those): only when a reliable
  writer sends HEARTBEATs and how long it ignores NACKs for a sample it has just sent.

  Why: with the defaults (heartbeat every 3 s, no NACK suppression) each sample keeps its
  ReaderProxy entry until the next heartbeat is acknowledged, up to the 1000-sample history;
  the NACK-suppression event, restarted for every sample and every reader, then walks that
  whole list on the event thread, every time. Heartbeats every 50 ms keep the list at ~10
  samples per reader, and a 50 ms suppression lets the event fire about once per burst.
  A sample lost on the way (SHM port overflow) is repaired within ~0.1 s instead of ~3 s.
  Measured with `acm-sim bench` (docs/performance.md).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="acm_sim_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>50000000</nanosec></heartbeatPeriod>
      <nackSupressionDuration><sec>0</sec><nanosec>50000000</nanosec></nackSupressionDuration>
    </times>
  </data_writer>
</profiles>
