# The root config. Groups select one option each; experiments (+experiment=NAME) and sweeps (+sweep=NAME)
# are deltas on top of this file and are not listed here. The run's own keys (name, seed, trials,
# task_file, threads) and their defaults are RunConfig in contactplan/config.py.
defaults:
  - /schema@_here_: run
  - job: plan
  - problem: cube
  - robot: two_fingers
  - method: mcts_u
  - logger: none
  - override hydra/help: contactplan
  - _self_

hydra:
  job:
    name: contactplan
    chdir: false
    config:
      override_dirname:
        # Keys that do not tell two runs of a sweep apart stay out of the sub-folder names (seed stays in);
        # job.objective and job.dataset_dir hold a '/', which would nest folders.
        exclude_keys:
          - sweep
          - job.objective
          - job.dataset_dir
          - job.progress
          - logger
          - logger.mode
          - logger.project
          - logger.tags
          - logger.group
  run:
    dir: outputs/${job.name}/${name}/${now:%Y-%m-%d_%H-%M-%S}
  sweep:
    dir: outputs/${job.name}/${name}/multirun_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.override_dirname}
