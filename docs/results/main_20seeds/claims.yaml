# Experiment 12's pre-stated claims (#28), committed before the first of its runs started.
# Nothing in this file may change once a run has finished; the report (qmacn-results) states, for each
# claim below, whether it holds under the rule written here.
#
# Data: profile.yaml in this folder, 20 seeds (400-419). Every claim compares two benchmarks on the seeds
# both have finished; runs with the same seed share their training and evaluation episodes, so every
# test is paired by seed (n = 20 pairs when complete).
#
# Metrics (one value per seed):
#   final_total_reward  mean total reward of the last 10 % of the training episodes (final_fraction)
#   greedy_support      mean support rate of the trained fleet, 100 greedy evaluation episodes in its
#                       training env (the ideal env; a noise-trained fleet's own noise)
#   noisy_support       mean support rate of the trained fleet, 100 greedy evaluation episodes in the
#                       dual-noise env (experiment.inference_noise)
#
# Tests (alpha 0.05, every p two-sided unless stated):
#   superiority   "a > b". Paired t-test on the differences d = a - b AND exact Wilcoxon signed-rank test on
#                 d (scipy method "exact"; where d has zeros or ties, the normal approximation with
#                 continuity correction, reported as such). Each p is Holm-corrected within the claim's
#                 family (the t p-values together, the Wilcoxon p-values together). Verdict: "holds" when
#                 both corrected p < 0.05 and mean(d) > 0; "reversed" when both < 0.05 and mean(d) < 0;
#                 "undetermined" otherwise.
#   equivalence   "a and b are equivalent within +-margin_pct % of mean(b)". TOST: two one-sided paired
#                 t-tests of d against -delta and +delta (delta = margin_pct/100 * mean(b) over the pairs),
#                 p = the larger one-sided p; the same with two one-sided exact Wilcoxon tests on d + delta
#                 and d - delta. Holm within the family as above. Verdict: "equivalent" when both corrected
#                 p < 0.05; "not shown" otherwise (a difference is then judged by the pair's superiority
#                 claim where one is stated).
#
# Margin: 10 % of the reference's final reward (about 4 reward units at QMACN's level). Chosen before the
# runs because it is less than half of what training adds on this world (QMACN over the random walk: +26 %
# to +32 % in Experiments 7-10) and larger than the half-width of the 90 % interval 20 seeds are expected to
# give (paired seed-to-seed sd of 3-6 in Experiments 7-10: half-width about 1.2-2.3 units, 3-6 %).
#
# Families: each family is one table of the report, Holm-corrected on its own. Claims of different
# families answer different questions and are not corrected together.
alpha: 0.05
margin_pct: 10.0
claims:
  # ---- family main: the paper's comparative table (Table "Comparative Analysis of QMACN") ----
  - id: qmacn_vs_cmarl
    family: main
    question: Does QMACN reach a higher final reward than CMARL (the parameter-matched classical baseline)?
    test: superiority
    metric: final_total_reward
    a: qmacn
    b: cmarl
  - id: qmacn_vs_random
    family: main
    question: Does QMACN beat the random walk?
    test: superiority
    metric: final_total_reward
    a: qmacn
    b: random
  - id: cmarl_vs_random
    family: main
    question: Does CMARL beat the random walk?
    test: superiority
    metric: final_total_reward
    a: cmarl
    b: random
  - id: qmacn_state_vs_cmarl
    family: main
    question: Does QMACN trained with state noise beat CMARL?
    test: superiority
    metric: final_total_reward
    a: qmacn_state
    b: cmarl
  - id: qmacn_action_vs_cmarl
    family: main
    question: Does QMACN trained with action noise beat CMARL?
    test: superiority
    metric: final_total_reward
    a: qmacn_action
    b: cmarl
  - id: qmacn_dual_vs_cmarl
    family: main
    question: Does QMACN trained with dual noise beat CMARL?
    test: superiority
    metric: final_total_reward
    a: qmacn_dual
    b: cmarl
  - id: qmacn_vs_cmarl_support
    family: main
    question: Does the trained QMACN fleet serve more users (greedy) than the trained CMARL fleet?
    test: superiority
    metric: greedy_support
    a: qmacn
    b: cmarl
  # ---- family noise: the paper's inference table (noise robustness), in the dual-noise env ----
  - id: dual_trained_robust
    family: noise
    question: Under dual noise, does the dual-noise-trained fleet serve more users than the ideal-trained one?
    test: superiority
    metric: noisy_support
    a: qmacn_dual
    b: qmacn
  - id: state_trained_robust
    family: noise
    question: Under dual noise, does the state-noise-trained fleet serve more users than the ideal-trained one?
    test: superiority
    metric: noisy_support
    a: qmacn_state
    b: qmacn
  - id: action_trained_robust
    family: noise
    question: Under dual noise, does the action-noise-trained fleet serve more users than the ideal-trained one?
    test: superiority
    metric: noisy_support
    a: qmacn_action
    b: qmacn
  # ---- family controls: which ingredient explains QMACN's lead (final total reward) ----
  - id: quantum_vs_bounded_actors
    family: controls
    question: Do quantum actors beat MLP actors whose logits are bounded by beta_a (both with the MLP critic)?
    test: superiority
    metric: final_total_reward
    a: qmacn_mlp_critic
    b: mlp_bounded
  - id: quantum_as_good_as_bounded_actors
    family: controls
    question: Are quantum actors and beta_a-bounded MLP actors equivalent within 10 % (both with the MLP critic)?
    test: equivalence
    metric: final_total_reward
    a: qmacn_mlp_critic
    b: mlp_bounded
  - id: bounding_lifts_mlp_actors
    family: controls
    question: Does bounding the logits by beta_a lift MLP actors (MLP critic)?
    test: superiority
    metric: final_total_reward
    a: mlp_bounded
    b: cmarl
  - id: quantum_vs_mlp_actors
    family: controls
    question: Do quantum actors beat unbounded MLP actors (both with the MLP critic)?
    test: superiority
    metric: final_total_reward
    a: qmacn_mlp_critic
    b: cmarl
  - id: quantum_vs_mlp_critic
    family: controls
    question: Does the quantum critic beat the MLP critic (both with quantum actors)?
    test: superiority
    metric: final_total_reward
    a: qmacn
    b: qmacn_mlp_critic
  - id: quantum_as_good_as_mlp_critic
    family: controls
    question: Are the quantum and the MLP critic equivalent within 10 % (both with quantum actors)?
    test: equivalence
    metric: final_total_reward
    a: qmacn
    b: qmacn_mlp_critic
  - id: learned_vs_constant_critic
    family: controls
    question: Does a learned (quantum) critic beat a constant baseline (quantum actors)?
    test: superiority
    metric: final_total_reward
    a: qmacn
    b: qmacn_constant_critic
  - id: qmacn_vs_cmarl_w64
    family: controls
    question: Does QMACN beat CMARL at the paper's width 64?
    test: superiority
    metric: final_total_reward
    a: qmacn
    b: cmarl_w64
  - id: cmarl_w64_vs_cmarl
    family: controls
    question: Does CMARL at width 64 beat the parameter-matched CMARL?
    test: superiority
    metric: final_total_reward
    a: cmarl_w64
    b: cmarl
