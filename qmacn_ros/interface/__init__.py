"""The contract layer: what crosses a process boundary or is read by more than one of fleet/, bag/, nodes/.

It depends only on the core below it (schema, seeding, env, quantum, learning), never on
experiments/, bag/, fleet/, nodes/ or tools/ (test/test_architecture.py). Nothing here imports rclpy.

* :mod:`.profile`     the loaded profile (ProjectConfig, load_config, resolve_profile) and the env digest
* :mod:`.geodesy`     the profile's geodetic origin of the map frame, ENU metres <-> WGS-84
* :mod:`.experiment`  the profile's ``experiment`` section (ExperimentConfig)
* :mod:`.benchmarks`  every benchmark an experiment can list (the names ``experiment.benchmarks`` takes)
* :mod:`.topics`      the fleet's topic table: names, message types, writer and reader QoS
* :mod:`.status`      the status records (learner, agent, recorder) and their word layouts
* :mod:`.parameters`  the actor-parameter packet: layout, checksum, validation
* :mod:`.malformed`   MalformedError (a received message or packet that cannot be used) and the digest check
"""
