# The README's commands. Each target makes .venv on first use (torch first and pinned, then the package
# and the example plugin, editable); the stamp file keeps a second `make` from reinstalling.
PYTHON ?= $(shell command -v python3.11 2>/dev/null || command -v python3)
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.contactplan-installed
ARGS   ?=

.PHONY: setup run test test-fast bench lint guide policies

setup: $(STAMP)

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)

# torch goes first: anything that needs torch would otherwise pull a CUDA build of a newer torch.
$(STAMP): $(BIN)/python pyproject.toml plugins/contactplan_example/pyproject.toml
	$(BIN)/python -m pip install torch==2.13.0
	$(BIN)/python -m pip install -e '.[dev]'
	$(BIN)/python -m pip install -e plugins/contactplan_example
	touch $@

run: $(STAMP)  ## the default experiment; extra overrides with ARGS="key=value ..."
	$(BIN)/python -m contactplan $(ARGS)

test: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/pytest -q

test-fast: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/pytest -q -m "not slow"

bench: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m contactplan +experiment=manip_primitives trials=10 logger=none

# The learned cube guide that method=learned_mcts uses (checkpoints/cube_*.pt): collect the search data on the
# training seed (resumes where it stopped), then train the policy-value network and the feasibility classifier.
guide: $(STAMP)
	OMP_NUM_THREADS=1 $(BIN)/python -m contactplan +experiment=manip_collect job.progress=false \
	  hydra.run.dir=outputs/collect/manip_collect/guide
	OMP_NUM_THREADS=1 $(BIN)/python -m contactplan +experiment=manip_train_policy_value job.progress=false \
	  job.export=checkpoints/cube_policy_value.pt
	OMP_NUM_THREADS=1 $(BIN)/python -m contactplan +experiment=manip_train_feasibility job.progress=false \
	  job.export=checkpoints/cube_feasibility.pt

# The locomotion policies that the stones_* policy experiments use (checkpoints/stones_*.pt): the multimod and
# multigoal demonstrations on the training seed (each resumes where it stopped; multigoal: maps 0-139 in two
# joblib shards), then the six trainings. The shipped checkpoints learnt from data collected with the success
# test of before the PyBullet contact fix (73eac00), which ended as leg strikes the runs that came within a
# few mm of a stone: `make policies DATA_REV=526e71b` collects with that commit's code (a git worktree in
# outputs/data_rev/) and so gives their data; without DATA_REV the collections run this checkout's code, which
# keeps those runs (other data, other models). The multigoal demonstrations run at the MPC CoM-tracking
# weights that the shipped multigoal checkpoints' data ran at (MULTIGOAL_MPC, pinned: the CentroidalADMMConfig
# default since cc76bca, which 526e71b's code predates); the multimod ones at 526e71b's default, (1e3, 1e3,
# 1e4).
DATA_REV ?=
COLLECT_IN := $(if $(DATA_REV),outputs/data_rev/$(DATA_REV),.)
POLICY_RUN = OMP_NUM_THREADS=1 $(BIN)/python -m contactplan logger=none job.progress=false
COLLECT_RUN = cd $(COLLECT_IN) && OMP_NUM_THREADS=1 $(CURDIR)/$(BIN)/python -m contactplan
# (--multirun goes before every override: argparse takes the overrides in one run of arguments)
MULTIGOAL_MPC = 'method.solver.weight_com=[3e3,3e3,3e4]'
MULTIGOAL = $(COLLECT_RUN) --multirun logger=none job.progress=false +experiment=stones_collect_multigoal \
  hydra/launcher=joblib hydra.launcher.n_jobs=2 job.shard=0,1 job.n_shards=2 $(MULTIGOAL_MPC) \
  job.dataset_dir=$(CURDIR)/outputs/datasets/stones/multigoal
policies: $(STAMP)
	$(if $(DATA_REV),test -d $(COLLECT_IN) || git worktree add --detach $(COLLECT_IN) $(DATA_REV))
	$(COLLECT_RUN) logger=none job.progress=false +experiment=stones_collect_multimod \
	  job.dataset_dir=$(CURDIR)/outputs/datasets/stones/multimod hydra.run.dir=$(CURDIR)/outputs/collect/stones_multimod
	$(MULTIGOAL) job.n_maps=140 hydra.sweep.dir=$(CURDIR)/outputs/collect/stones_multigoal140
	$(POLICY_RUN) +experiment=stones_train_mlp job.export=checkpoints/stones_mlp_multimod.pt
	$(POLICY_RUN) +experiment=stones_train_pointer_net job.export=checkpoints/stones_pointer_net_multimod.pt
	$(POLICY_RUN) +experiment=stones_train_diffusion job.export=checkpoints/stones_unet1d_multimod.pt \
	  job.export_dtype=float16
	$(POLICY_RUN) +experiment=stones_train_diffusion_local \
	  job.export=checkpoints/stones_unet1d_local_multimod.pt job.export_dtype=float16
	$(POLICY_RUN) +experiment=stones_train_diffusion_multigoal \
	  job.export=checkpoints/stones_unet1d_multigoal.pt job.export_dtype=float16
	$(POLICY_RUN) +experiment=stones_train_diffusion_local_multigoal \
	  job.export=checkpoints/stones_unet1d_local_multigoal.pt job.export_dtype=float16

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
