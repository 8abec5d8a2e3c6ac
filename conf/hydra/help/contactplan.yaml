# @package hydra.help
app_name: contactplan

header: |
  ${hydra.help.app_name}: long-horizon contact planning (MCTS over contact choices + biconvex ADMM).

  Usage:
    python -m contactplan [+experiment=NAME] [group=option] [key=value ...]
    python -m contactplan --multirun group=a,b key=1,2     (one run per combination)
    python -m contactplan +sweep=NAME                      (an ablation from conf/sweep/)

  Examples:
    python -m contactplan +experiment=manip_primitives trials=10 seed=1
    python -m contactplan +experiment=table1 trials=5              (MIQP vs MCTS^U, paper Table 1)
    python -m contactplan +experiment=stones_plan simulator=mujoco (Solo12 on stepping stones)
    python -m contactplan method=random_shooting method.searcher.budget=50 hydra.run.dir=/tmp/run
    python -m contactplan logger=wandb                     (offline; upload later with `wandb sync`)

  Runs are written to outputs/<job>/<name>/<date_time>/ (metrics.json, resolved config, log).

footer: |
  Plugins installed with `pip install -e <plugin>` add their own options to the groups above.
  Use --cfg job to print the composed config with every default, --hydra-help for Hydra's own options,
  HYDRA_FULL_ERROR=1 for full tracebacks.

template: |
  ${hydra.help.header}
  == Config groups ==
  Choose one option per group (group=option):

  $APP_CONFIG_GROUPS

  == Config ==
  The components chosen by default (every key and its default: --cfg job; override any: key=value):

  $CONFIG

  ${hydra.help.footer}
