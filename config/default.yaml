# qmacn_ros profile: default
# Sections: env (the world, qmacn_ros.env), actor and critic (the QNNs, qmacn_ros.quantum),
# training (CTDE, qmacn_ros.learning), experiment (qmacn-experiment).
env: {}
actor: {}
critic: {}
training: {}
experiment: {}
