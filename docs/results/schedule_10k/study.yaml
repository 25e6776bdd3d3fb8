# Experiments 8 and 10 compare schedules on their reported seeds 200-204; the selection is docs/results/schedule's (seeds 0-2)
selects: false
