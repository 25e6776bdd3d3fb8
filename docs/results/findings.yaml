# The findings table that opens docs/results.md: one answer per question (qmacn-results findings writes
# the table from the reports named here; test/test_findings.py checks that the page equals it).
# source: a folder under docs/results; table: prestated (its claims.json, claim = id), paper or controls
# (its report.json, claim = the start of the claim's text), schedule (its schedule.json).
# When an experiment with more seeds answers a question, point the question at it (one answer each).
findings:
  - question: Does QMACN reach a higher final reward than CMARL (the paper's schedule)?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: qmacn_vs_cmarl
  - question: Does the trained QMACN fleet serve more users (greedy) than the trained CMARL fleet?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: qmacn_vs_cmarl_support
  - question: Does QMACN beat the random walk?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: qmacn_vs_random
  - question: Does CMARL beat the random walk?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: cmarl_vs_random
  - question: Does QMACN trained with dual noise beat CMARL?
    experiment: Experiment 7
    source: all_10k
    table: paper
    claim: QMACN w/ dual noise beats CMARL
  - question: Under the paper's dual noise, does the dual-noise-trained fleet serve more users than the ideal-trained one?
    experiment: Experiment 7
    source: all_10k
    table: paper
    claim: in the noisy env, QMACN w/ dual noise serves more users than ideal QMACN
  - question: Under strong dual noise, does the fleet trained in it serve more users than the ideal-trained one?
    experiment: Experiment 7
    source: all_10k
    table: paper
    claim: in the strong dual-noise env, QMACN w/ strong dual noise serves more users than ideal QMACN
  - question: At 1 update round per episode, do quantum actors beat beta_a-bounded MLP actors (MLP critic)?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: quantum_vs_bounded_actors
  - question: At 1 update round per episode, are quantum actors and beta_a-bounded MLP actors equivalent within 10 % (MLP critic)?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: quantum_as_good_as_bounded_actors
  - question: Does bounding the logits by beta_a lift MLP actors (MLP critic)?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: bounding_lifts_mlp_actors
  - question: At 16 update rounds per episode, do quantum actors beat beta_a-bounded MLP actors (MLP critic)?
    experiment: Experiment 10
    source: schedule_10k/u16
    table: controls
    claim: quantum actors over MLP actors with bounded logits
  - question: Do quantum actors beat unbounded MLP actors (MLP critic)?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: quantum_vs_mlp_actors
  - question: Does the quantum critic beat the MLP critic (quantum actors)?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: quantum_vs_mlp_critic
  - question: Are the quantum and the MLP critic equivalent within 10 % (quantum actors)?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: quantum_as_good_as_mlp_critic
  - question: Does a learned critic beat a constant baseline (quantum actors)?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: learned_vs_constant_critic
  - question: Does QMACN beat CMARL at the paper's width 64?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: qmacn_vs_cmarl_w64
  - question: Does CMARL at the paper's width 64 beat CMARL at the matched width?
    experiment: Experiment 12
    source: main_20seeds
    table: prestated
    claim: cmarl_w64_vs_cmarl
  - question: Do 16 update rounds per episode lift QMACN over the paper's 1 (10 000 episodes)?
    experiment: Experiments 8 and 10
    source: schedule_10k
    table: schedule
    claim: "qmacn final reward: 16 > 1 rounds"
  - question: Do 16 update rounds per episode lift CMARL over the paper's 1 (10 000 episodes)?
    experiment: Experiments 8 and 10
    source: schedule_10k
    table: schedule
    claim: "cmarl final reward: 16 > 1 rounds"
  - question: Is the default actor learning rate 1e-3 better than 1e-2?
    experiment: Experiment 7
    source: all_10k
    table: paper
    claim: lr 0.001 beats lr 0.01
  - question: Is the default actor learning rate 1e-3 better than 1e-4?
    experiment: Experiment 7
    source: all_10k
    table: paper
    claim: lr 0.001 beats lr 0.0001
  - question: Do trained fleets keep more energy than untrained ones (average residual)?
    experiment: Experiment 7
    source: all_10k
    table: paper
    claim: trained fleets keep more energy than untrained ones (average residual)
