<?xml version="1.0" encoding="UTF-8"?>
<!-- Access control for a mtaps session under DDS Security (sros2 policy format, version 0.2.0).
     One enclave per process; a topic not granted is denied. See docs/security.md for the keystore and
     enclave commands. Not run here: the Fast DDS of the PyPI wheels has no security libraries. -->
<policy version="0.2.0">
  <contexts>
    <!-- the grid world: the only publisher of transitions and of the map -->
    <context path="/mtaps/env">
      <profiles>
        <profile ns="/" node="env_node">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/mtaps/transition</topic>
            <topic>/mtaps/env/info</topic>
            <topic>/mtaps/env/state</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/mtaps/action</topic>
            <topic>/mtaps/feedback</topic>
            <topic>/mtaps/teacher_events</topic>
            <topic>/mtaps/teachers/*/alive</topic>
            <topic>/mtaps/env/control</topic>
          </topics>
        </profile>
      </profiles>
    </context>
    <!-- the learner: the only publisher of actions and status, and of LOST events -->
    <context path="/mtaps/learner">
      <profiles>
        <profile ns="/" node="learner_node">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/mtaps/action</topic>
            <topic>/mtaps/learner/status</topic>
            <topic>/mtaps/teacher_events</topic>
            <topic>/mtaps/markers</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/mtaps/transition</topic>
            <topic>/mtaps/feedback</topic>
            <topic>/mtaps/teacher_events</topic>
            <topic>/mtaps/env/info</topic>
            <topic>/mtaps/env/state</topic>
            <topic>/mtaps/teachers/*/alive</topic>
          </topics>
        </profile>
      </profiles>
    </context>
    <!-- the recorder: reads everything, publishes nothing of the session -->
    <context path="/mtaps/recorder">
      <profiles>
        <profile ns="/" node="recorder">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics subscribe="ALLOW">
            <topic>/mtaps/*</topic>
          </topics>
        </profile>
      </profiles>
    </context>
    <!-- the `mtaps session` observer: reads, publishes nothing of the session -->
    <context path="/mtaps/session">
      <profiles>
        <profile ns="/" node="mtaps_session">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics subscribe="ALLOW">
            <topic>/mtaps/transition</topic>
            <topic>/mtaps/feedback</topic>
            <topic>/mtaps/teacher_events</topic>
            <topic>/mtaps/learner/status</topic>
          </topics>
        </profile>
      </profiles>
    </context>
    <!-- the demo's first oracle: may say only what a teacher says, and only its own heartbeat -->
    <context path="/mtaps/teachers/biased_right">
      <profiles>
        <profile ns="/" node="biased_right">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/mtaps/feedback</topic>
            <topic>/mtaps/teacher_events</topic>
            <topic>/mtaps/teachers/biased_right/alive</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/mtaps/action</topic>
            <topic>/mtaps/transition</topic>
            <topic>/mtaps/env/info</topic>
            <topic>/mtaps/env/state</topic>
            <topic>/mtaps/teacher_events</topic>
            <topic>/mtaps/learner/status</topic>
          </topics>
        </profile>
      </profiles>
    </context>
    <!-- the demo's second oracle: may say only what a teacher says, and only its own heartbeat -->
    <context path="/mtaps/teachers/biased_left">
      <profiles>
        <profile ns="/" node="biased_left">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/mtaps/feedback</topic>
            <topic>/mtaps/teacher_events</topic>
            <topic>/mtaps/teachers/biased_left/alive</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/mtaps/action</topic>
            <topic>/mtaps/transition</topic>
            <topic>/mtaps/env/info</topic>
            <topic>/mtaps/env/state</topic>
            <topic>/mtaps/teacher_events</topic>
            <topic>/mtaps/learner/status</topic>
          </topics>
        </profile>
      </profiles>
    </context>
    <!-- a person at a terminal (mtaps teach, id alice); add one context per allow-listed teacher: may say only what a teacher says, and only its own heartbeat -->
    <context path="/mtaps/teachers/alice">
      <profiles>
        <profile ns="/" node="alice">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/parameter_events</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/parameter_events</topic>
          </topics>
          <services reply="ALLOW">
            <service>~/describe_parameters</service>
            <service>~/get_parameter_types</service>
            <service>~/get_parameters</service>
            <service>~/list_parameters</service>
            <service>~/set_parameters</service>
            <service>~/set_parameters_atomically</service>
            <service>~/get_type_description</service>
          </services>
          <topics publish="ALLOW">
            <topic>/mtaps/feedback</topic>
            <topic>/mtaps/teacher_events</topic>
            <topic>/mtaps/teachers/alice/alive</topic>
            <topic>/mtaps/teachers/alice/keys</topic>
            <topic>/mtaps/env/control</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/mtaps/action</topic>
            <topic>/mtaps/transition</topic>
            <topic>/mtaps/env/info</topic>
            <topic>/mtaps/env/state</topic>
            <topic>/mtaps/teacher_events</topic>
            <topic>/mtaps/learner/status</topic>
          </topics>
        </profile>
      </profiles>
    </context>
    <!-- the experimenter's `mtaps pace`: pause, resume and start, and the env's answer -->
    <context path="/mtaps/pace">
      <profiles>
        <profile ns="/" node="mtaps_pace">
          <topics publish="ALLOW">
            <topic>/rosout</topic>
            <topic>/mtaps/env/control</topic>
          </topics>
          <topics subscribe="ALLOW">
            <topic>/mtaps/env/state</topic>
          </topics>
        </profile>
      </profiles>
    </context>
  </contexts>
</policy>
