<?xml version="1.0" encoding="UTF-8"?>
<!-- Generated from the topic contract (isac_common/topics.py) by sros2-policy for namespace /uav1 and the jammer vehicle in /uav2; a test checks it against the running graph. -->
<policy version="0.2.0">
  <enclaves>
    <enclave path="/uav1/sim_node">
      <profiles>
        <profile ns="/uav1" node="sim_node">
          <topics publish="ALLOW">
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>/uav2/isac/uav/pose</topic>
            <topic>clock</topic>
            <topic>isac/bob/feedback</topic>
            <topic>isac/echoes</topic>
            <topic>isac/eve/path</topic>
            <topic>isac/radar/frame</topic>
            <topic>isac/truth/bob</topic>
            <topic>isac/truth/eve</topic>
            <topic>isac/truth/jammer</topic>
            <topic>isac/uav/pose</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/diagnostics</topic>
            <topic>/uav2/isac/uav/waypoint</topic>
            <topic>/uav2/link/jammer</topic>
            <topic>isac/uav/waypoint</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/uav1/sensing_node">
      <profiles>
        <profile ns="/uav1" node="sensing_node">
          <topics publish="ALLOW">
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>isac/bob/echo</topic>
            <topic>isac/bob/range</topic>
            <topic>isac/echoes/others</topic>
            <topic>~/transition_event</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>clock</topic>
            <topic>isac/bob/predicted</topic>
            <topic>isac/echoes</topic>
            <topic>isac/radar/frame</topic>
            <topic>isac/uav/pose</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/change_state</service>
            <service>~/describe_parameters</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_state</service>
            <service>~/get_transition_graph</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/uav1/tracker_node">
      <profiles>
        <profile ns="/uav1" node="tracker_node">
          <topics publish="ALLOW">
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>isac/bob/predicted</topic>
            <topic>isac/bob/predicted_state</topic>
            <topic>isac/bob/state</topic>
            <topic>isac/eve/cloud</topic>
            <topic>isac/eve/predicted</topic>
            <topic>isac/eve/state</topic>
            <topic>~/transition_event</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>clock</topic>
            <topic>isac/bob/echo</topic>
            <topic>isac/bob/feedback</topic>
            <topic>isac/bob/range</topic>
            <topic>isac/echoes/others</topic>
            <topic>isac/uav/pose</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/change_state</service>
            <service>~/describe_parameters</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_state</service>
            <service>~/get_transition_graph</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/uav1/planner_node">
      <profiles>
        <profile ns="/uav1" node="planner_node">
          <topics publish="ALLOW">
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>isac/uav/waypoint</topic>
            <topic>link/plan</topic>
            <topic>~/transition_event</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/uav2/link/jammer</topic>
            <topic>clock</topic>
            <topic>isac/bob/predicted</topic>
            <topic>isac/bob/predicted_state</topic>
            <topic>isac/eve/cloud</topic>
            <topic>isac/eve/path</topic>
            <topic>isac/eve/predicted</topic>
            <topic>isac/uav/pose</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/change_state</service>
            <service>~/describe_parameters</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_state</service>
            <service>~/get_transition_graph</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/uav1/recorder">
      <profiles>
        <profile ns="/uav1" node="recorder">
          <topics publish="ALLOW">
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/diagnostics</topic>
            <topic>/uav2/isac/uav/pose</topic>
            <topic>/uav2/isac/uav/waypoint</topic>
            <topic>/uav2/link/jammer</topic>
            <topic>clock</topic>
            <topic>isac/bob/echo</topic>
            <topic>isac/bob/feedback</topic>
            <topic>isac/bob/predicted</topic>
            <topic>isac/bob/predicted_state</topic>
            <topic>isac/bob/range</topic>
            <topic>isac/bob/state</topic>
            <topic>isac/echoes</topic>
            <topic>isac/echoes/others</topic>
            <topic>isac/eve/cloud</topic>
            <topic>isac/eve/path</topic>
            <topic>isac/eve/predicted</topic>
            <topic>isac/eve/state</topic>
            <topic>isac/radar/frame</topic>
            <topic>isac/truth/bob</topic>
            <topic>isac/truth/eve</topic>
            <topic>isac/truth/jammer</topic>
            <topic>isac/uav/pose</topic>
            <topic>isac/uav/waypoint</topic>
            <topic>link/plan</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/uav1/lifecycle_driver">
      <profiles>
        <profile ns="/uav1" node="lifecycle_driver">
          <topics publish="ALLOW">
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/get_type_description</service>
          </services>
          <services request="ALLOW">
            <service>/uav2/jammer_node/change_state</service>
            <service>/uav2/jammer_node/get_state</service>
            <service>planner_node/change_state</service>
            <service>planner_node/get_state</service>
            <service>sensing_node/change_state</service>
            <service>sensing_node/get_state</service>
            <service>tracker_node/change_state</service>
            <service>tracker_node/get_state</service>
          </services>
        </profile>
      </profiles>
    </enclave>
    <enclave path="/uav2/jammer_node">
      <profiles>
        <profile ns="/uav2" node="jammer_node">
          <topics publish="ALLOW">
            <topic>/diagnostics</topic>
            <topic>/parameter_events</topic>
            <topic>/rosout</topic>
            <topic>isac/uav/waypoint</topic>
            <topic>link/jammer</topic>
            <topic>~/transition_event</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/uav1/clock</topic>
            <topic>/uav1/link/plan</topic>
            <topic>isac/uav/pose</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/change_state</service>
            <service>~/describe_parameters</service>
            <service>~/get_available_states</service>
            <service>~/get_available_transitions</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/get_state</service>
            <service>~/get_transition_graph</service>
            <service>~/get_type_description</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
          </services>
        </profile>
      </profiles>
    </enclave>
  </enclaves>
</policy>
