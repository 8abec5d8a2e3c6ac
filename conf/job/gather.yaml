# Tables of a multirun folder: one row per sub-run, shards merged into one comparison table, ablations over
# seeds (median, min, max). Example:
#   python -m contactplan job=gather job.sweep_dir=outputs/compare/table1/multirun_2026-01-01_12-00-00
name: gather
sweep_dir: null      # the multirun folder (hydra.sweep.dir of the sweep)
objective: null
