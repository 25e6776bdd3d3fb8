# Which reports each section of docs/results.md quotes (test/test_results_numbers.py checks that every number a
# section quotes is a value of them at the precision quoted; see qmacn_ros/experiments/page_numbers.py).
# heading: the start of the section's `## ` heading; sources: files or folders under docs/results/ (a folder:
# every .json, .md and .yaml in it, its profile included); allow: numbers written as the page writes them
# that are no report value, each with the reason.
sections:
  - heading: Findings
    sources: [main_20seeds, all_10k, schedule_10k]
  - heading: Summary
    sources: [all_10k, full_10k, full_u4, schedule_10k, main_native_300, schedule, main_20seeds]
  - heading: "Experiment 1:"
    sources: [reduced_300]
    # Experiments 1-4 and the single-seed checks predate the raw-data archives: their episode windows, greedy
    # evaluations, checkpoint inspections and learning rates (2.5e-4, 5e-5) come from run logs that no
    # committed report holds; the values are listed so that a new or changed number still fails the test.
    allow: ["30", "1000", "0.98", "2.5e-4", "0.275", "5e-5", "34.4", "32.6", "24.7", "29.1", "30.2", "21.7", "0", "75",
            "60.9", "37.2", "45", "321", "76"]
  - heading: "Experiment 2:"
    sources: [main_1000]
    # first-100-episode rewards, greedy trained/untrained evaluations, step counts: run logs, no report (see above)
    allow: ["34.0", "31.6", "32.6", "31.5", "33.8", "33.6", "33.4", "27.2", "26.8", "29.1", "60.9", "129", "170"]
  - heading: "Diagnosis:"
    sources: [sanity_more_updates.yaml, critic_check.json, critic_check_v1.json]
    # single-seed checks run by hand before the raw archives (rewards, update counts, critic errors): run logs
    allow: ["31.8", "36", "150", "240", "0.23", "19.6", "213", "32.8", "33.6", "6.4", "8.5", "1440", "6.8", "2.7",
            "3.3", "3.2", "9.4", "0.42", "0.19", "9.2", "9.9", "3.4", "32.5", "31.0", "2.5", "29.6", "4800", "19 200"]
  - heading: "2026-12-14: the quantum critic"
    sources: [sanity_more_updates.yaml, critic_check.json]
    # the encoding-angle check: single-seed runs and critic fits from run logs, no committed report
    allow: ["576", "271", "31.0", "32.8", "33.6", "6.40", "8.50", "32.2", "0.06", "3.44", "33.1", "34.7", "35.9",
            "136", "165", "0.015", "0.016", "40.7", "9.39", "7.7", "3.2", "31", "19.6", "9.4", "0.42", "0.19",
            "30.7", "26.7", "0.024", "0.014", "7.4", "3.3"]
  - heading: "Experiment 3 "
    sources: [updates16_300]
    # mean greedy gains (trained - untrained, over seeds and for seed 0) are differences, not stored values
    allow: ["11.4", "3.9", "10.9"]
  - heading: "Experiment 4 "
    sources: [updates16_1000, updates16_300]
    # 100-episode window means (episodes 201-300 ... 901-1000) and greedy evaluations of Experiment 4 are from
    # run logs (no raw archive); 39: minutes of run time
    allow: ["39", "201", "401", "601", "700", "901", "400", "35.8", "37.9", "39.7", "34.3", "35.7", "37.4", "37.2", "31.9",
            "34.7", "34.4", "9.1", "38.0", "37.8", "30.9", "32.3", "22.8"]
  - heading: "Experiment 5 "
    sources: [full_10k, controls_10k]
    # 0.1287: the reward scale c that reward_scale: auto computes (docs/training.md); 0.67, 0.74: the critic
    # check's R² (docs/training.md); 103, 202: seed numbers; 0.514: seed 103's 100-episode greedy support
    # (its evaluation log); the fleet rows (0.512 ... 36.6): scripts/fleet.sh demonstration runs, no report;
    # 36: "+36 to +47 %", the paper's Table inference range
    allow: ["0.1287", "0.67", "0.74", "103", "202", "0.514", "0.512", "0.695", "0.475", "0.561", "59.7", "0.575",
            "0.643", "0.506", "0.359", "0.469", "0.385", "36.6", "36"]
  - heading: "Experiment 7 "
    sources: [all_10k, noise_calibration.json, placement_ceiling.json]
    # 9, 35: run counts and minutes of the batches; 103: a seed number
    allow: ["9", "35", "103"]
  - heading: "Update-schedule study"
    sources: [schedule]
    # the last seed of seed ranges 100-104, 200-204, 300-304
    allow: ["104", "204", "304"]
  - heading: "Experiment 8 "
    sources: [full_u4, schedule_10k, schedule, all_10k/report.json, main_native_300/report.json]
    # the last seed of the ranges 100-104 and 300-304; "p 0.006, Holm 0.029": QMACN > CMARL at 1 round over the
    # study table as it was before Experiment 10 added its claims (6 testable of 8), which no committed report
    # holds any more (the page gives the current 0.052 beside it)
    allow: ["104", "304", "p 0.006, Holm 0.029"]
  - heading: "Experiment 9 "
    sources: [main_native_300, full_10k/report.json, full_u4/report.json, schedule_10k/schedule.json]
    # wall times in minutes (7.5, 34, 23, 66) and run-episodes/s (59, 71.5) of the timing, not of the report
    # 104: the last seed of 100-104
    allow: ["7.5", "34", "23", "59", "71.5", "66", "104"]
  - heading: "Experiment 10 "
    sources: [schedule_10k, schedule, full_u4/report.json, all_10k/report.json]
    # 55: runs in the folder; 39: minutes of run time; 104: the last seed of 100-104; 0.029: Experiment 8's
    # Holm value over its study table before this experiment extended it (see Experiment 8 above)
    allow: ["55", "39", "104", "0.029"]
  - heading: "Experiment 12 "
    sources: [main_20seeds, all_10k/report.json, full_u4/report.json, schedule_10k, main_native_300/report.json]
    # the number of runs packed after part 3 (7 benchmarks x 20 seeds; qmacn-results pack's log)
    allow: ["140"]
