# Experiment 11's pre-stated claims at 16 UAVs (#27 item 6), committed before the first of its runs started.
# Nothing in this file may change once a run has finished; the report (qmacn-results rebuild) states, for
# each claim below, whether it holds under the rule written here. The same claims are stated for the other
# scale (../m8/claims.yaml); each profile is its own experiment and its families are corrected on their own.
#
# Data: profile.yaml in this folder, 5 seeds (500-504), 2500 episodes. Every claim compares two benchmarks
# on the seeds both have finished; runs with the same seed share their training and evaluation episodes, so
# every test is paired by seed (n = 5 pairs when complete).
#
# Metrics (one value per seed):
#   final_total_reward  mean total reward of the last 10 % of the training episodes (episodes 2251-2500)
#   greedy_support      mean support rate of the trained fleet, 100 greedy evaluation episodes in its
#                       training env (the ideal env)
#
# Tests (alpha 0.05, every p two-sided unless stated), decision: t (below):
#   superiority   "a > b". Paired t-test on the differences d = a - b, Holm-corrected within the claim's
#                 family. Verdict: "holds" when the corrected p < 0.05 and mean(d) > 0; "reversed" when it is
#                 and mean(d) < 0; "undetermined" otherwise. The exact Wilcoxon signed-rank p (Holm within
#                 the family as well) is reported beside it as a check and does not decide: with 5 pairs its
#                 smallest two-sided value is 2/2^5 = 0.0625, so the rule of Experiment 12 (both tests) could
#                 never decide (Experiments 7-10, 5 seeds each, decided by the t-test too).
#   equivalence   "a and b are equivalent within +-margin_pct % of mean(b)". TOST: two one-sided paired
#                 t-tests of d against -delta and +delta (delta = margin_pct/100 * mean(b) over the pairs),
#                 p = the larger one-sided p, Holm within the family. Verdict: "equivalent" when the corrected
#                 p < 0.05; "not shown" otherwise (a difference is then judged by the pair's superiority
#                 claim).
#
# Margin: 5 % of the reference's final reward. Chosen before the runs so that an equivalence says more than
# "both near the random walk": at this training length the whole gain of training is small (on the 4-UAV
# world, Experiment 12's 20 seeds at episodes 2251-2500: QMACN +6.3 % over the random walk, +14.0 % over
# CMARL; at 10 000 episodes +31 %), and a margin larger than that gain could not tell a summary critic that
# works from one that does nothing. Stated before the runs as well: with 5 seeds this equivalence is
# unlikely to be shown (TOST at 5 % needs the paired seed-to-seed sd below about 0.7 delta, ~1.2 reward
# units; swapping the critic on the 4-UAV world gave a paired sd of 3.7 at episodes 2251-2500), and the
# superiority claims have low power at this length (on the 4-UAV numbers above a 5-seed t-test would pass
# Holm over 4 for QMACN > random walk in 11 % of the 5-seed subsets of those 20 seeds): "undetermined" or
# "not shown" is then the expected answer, not a finding of no difference.
#
# Families: each family is one table of the report, Holm-corrected on its own.
alpha: 0.05
margin_pct: 5.0
decision: t
claims:
  # ---- family main: QMACN's comparative table at 16 UAVs (the paper's benchmarks) ----
  - id: qmacn_vs_random
    family: main
    question: At 16 UAVs, does QMACN reach a higher final reward than the random walk?
    test: superiority
    metric: final_total_reward
    a: qmacn
    b: random
  - id: qmacn_vs_cmarl
    family: main
    question: At 16 UAVs, does QMACN reach a higher final reward than CMARL (parameter-matched)?
    test: superiority
    metric: final_total_reward
    a: qmacn
    b: cmarl
  - id: cmarl_vs_random
    family: main
    question: At 16 UAVs, does CMARL reach a higher final reward than the random walk?
    test: superiority
    metric: final_total_reward
    a: cmarl
    b: random
  - id: qmacn_vs_cmarl_support
    family: main
    question: At 16 UAVs, does the trained QMACN fleet serve more users (greedy) than the trained CMARL fleet?
    test: superiority
    metric: greedy_support
    a: qmacn
    b: cmarl
  # ---- family critic_input: the fixed-size uav_summary critic input against the paper's full state ----
  - id: summary_as_good_as_full
    family: critic_input
    question: At 16 UAVs, are QMACN with the uav_summary critic input and with the full state equivalent within 5 %?
    test: equivalence
    metric: final_total_reward
    a: qmacn_summary
    b: qmacn
  - id: summary_vs_full
    family: critic_input
    question: At 16 UAVs, does the uav_summary critic input give QMACN a different final reward than the full state?
    test: superiority
    metric: final_total_reward
    a: qmacn_summary
    b: qmacn
  - id: summary_vs_random
    family: critic_input
    question: At 16 UAVs, does QMACN with the uav_summary critic input beat the random walk?
    test: superiority
    metric: final_total_reward
    a: qmacn_summary
    b: random
