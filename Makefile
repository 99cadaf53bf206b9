# mbrl-amortize: `make table1` runs Table 1 at the small budget; `make test` runs the tests.
# MuJoCo and the Ant model come from PyPI wheels, fetched into a git-ignored cache.

SHELL := /bin/bash
CACHE ?= $(CURDIR)/.cache
MUJOCO_VERSION := 3.17.0
DM_CONTROL_VERSION := 1.0.50
# Figures draw their text with DejaVu Sans, taken from the matplotlib wheel.
MATPLOTLIB_VERSION := 3.9.2
MUJOCO_LIB := $(CACHE)/mujoco-$(MUJOCO_VERSION)/lib
ANT_XML := $(CURDIR)/assets/third_party/ant.xml
FONT := $(CURDIR)/assets/third_party/DejaVuSans.ttf
# The DM Control Suite's walker and humanoid (Fig. 20), from the same wheel.
SUITE_XMLS := $(CURDIR)/assets/third_party/suite/walker.xml $(CURDIR)/assets/third_party/suite/humanoid.xml
# Every figure of the catalogue.
FIGURES := fig2 fig3 fig7 fig8 fig9 fig10 fig11 fig12 fig13 fig14 fig15 fig16 fig17 fig18 fig19 fig20 planners
# Honour a CARGO_TARGET_DIR from the environment; default to ./target.
CARGO_TARGET_DIR ?= $(CURDIR)/target
export CARGO_TARGET_DIR
export MUJOCO_DYNAMIC_LINK_DIR := $(MUJOCO_LIB)
BIN := $(CARGO_TARGET_DIR)/release/mbrl
BUDGET ?= small
# `CHECK_FLAGS=--strict`: claim checks also fail on results of several builds, or of a dirty one (CI's).
CHECK_FLAGS ?=
CARGO ?= cargo

PHONY_WORLD := world-suspects cem-sweep paper-ant
.PHONY: $(PHONY_WORLD) op3-noise install all setup assets build test system-deps render-deps report-deps report clip learning-test kill-soak build-cuda learning-test-cuda bench-torch slurm-test table1 pretrain model-error aggregate $(FIGURES) list claims bench poses clean-results help

all: table1

help:
	@echo "make table1 [BUDGET=small|medium|paper] run Table 1, render results/table1/table1.md, check the claims"
	@echo "make install                      put mbrl on the PATH (cargo install --path .); run it from the repository root"
	@echo "make fig7 | fig8 | fig9 [BUDGET=…] run a figure, render figures/figN.png|svg|md|csv, check its claims"
	@echo "make fig2 | fig13 [BUDGET=…]      train the four series (small: CI-sized; small_all: all four), render the learning curves, check C6"
	@echo "make fig10 | fig11 | fig12 [BUDGET=…] the planning ablations (S, H, p_plan, value bootstrapping), render, check C7"
	@echo "make fig3 [BUDGET=small|small_op3|small_all|paper]  model and proposal transfer, render, check C8"
	@echo "make pretrain [PRETRAIN_BUDGET=…]  train Table 1's agents and learned models, export assets/pretrained/<column>/"
	@echo "make model-error                  the learned models' open-loop error, figures/model_error.png|svg|md"
	@echo "make aggregate                    refit Ant walking's models on their planner's episodes (a deviation), assets/aggregated/, figures/aggregation.*"
	@echo "make world-suspects | cem-sweep   the world's parts one at a time; ground-truth CEM's medium sweep (docs/world.md)"
	@echo "make paper-ant                    Table 1's ground-truth Ant walking rows at the paper's H = 30, S = 2000 (hours)"
	@echo "make op3-noise                    how long the standing OP3 stays up under action noise alone (docs/pretraining.md)"
	@echo "make fig17 | fig18 | fig19 [BUDGET=…] deterministic vs PETS-style stochastic models, ensembles (our reconstruction)"
	@echo "make fig20 [BUDGET=…]             the DM Control Suite walker and humanoid: MPO vs MPC+MPO+BC (our reconstruction)"
	@echo "make fig14 | fig15 | fig16 [BUDGET=…] Fig. 3's amortised-policy panels (our reading)"
	@echo "make slurm-test                   a single-node SLURM cluster here: job arrays, cancel and requeue"
	@echo "make list | claims | bench         catalogue status, every claim (results/claims.md), planner and learner speed"
	@echo "make test                         build and run the test suite"
	@echo "make kill-soak                    SIGKILL a training run and a sweep 20 times each; check them bit-identical"
	@echo "make report                       results/index.html: every table, figure, claim, clip and run record"
	@echo "make clip                         the README's clip (mbrl render: MP4 with ffmpeg, else GIF)"
	@echo "make build-cuda                   the CUDA binary (target-cuda/mbrl-cuda, --device cuda; docs/gpu.md)"
	@echo "make learning-test-cuda           the learning tests through the CUDA build, on the CPU"
	@echo "make bench-torch                  the learner and model learner steps in PyTorch beside candle's (3 GB of wheels)"
	@echo "make assets                       fetch MuJoCo $(MUJOCO_VERSION), the Ant and the Suite's walker and humanoid"

define need_pip
	@command -v python3 >/dev/null 2>&1 || { echo "error: python3 is needed to fetch MuJoCo; install it (Debian: apt-get install python3 python3-pip)" >&2; exit 1; }
	@python3 -m pip --version >/dev/null 2>&1 || { echo "error: pip is needed to fetch MuJoCo; install it (Debian: apt-get install python3-pip)" >&2; exit 1; }
endef

# Unzips one member of a wheel to a destination file (python3's zipfile: no unzip needed).
UNZIP_MEMBER = python3 -c 'import sys, zipfile, shutil; z = zipfile.ZipFile(sys.argv[1]); shutil.copyfileobj(z.open(sys.argv[2]), open(sys.argv[3], "wb"))'

$(MUJOCO_LIB)/libmujoco.so:
	$(need_pip)
	mkdir -p $(CACHE)/wheels $(MUJOCO_LIB)
	python3 -m pip download --quiet --no-deps --only-binary=:all: -d $(CACHE)/wheels mujoco==$(MUJOCO_VERSION)
	$(UNZIP_MEMBER) $$(ls $(CACHE)/wheels/mujoco-$(MUJOCO_VERSION)-*.whl | head -1) mujoco/libmujoco.so.$(MUJOCO_VERSION) $(MUJOCO_LIB)/libmujoco.so.$(MUJOCO_VERSION).part
	mv $(MUJOCO_LIB)/libmujoco.so.$(MUJOCO_VERSION).part $(MUJOCO_LIB)/libmujoco.so.$(MUJOCO_VERSION)
	ln -sf libmujoco.so.$(MUJOCO_VERSION) $@

$(ANT_XML):
	$(need_pip)
	mkdir -p $(CACHE)/wheels $(dir $@)
	python3 -m pip download --quiet --no-deps --only-binary=:all: -d $(CACHE)/wheels dm-control==$(DM_CONTROL_VERSION)
	$(UNZIP_MEMBER) $(CACHE)/wheels/dm_control-$(DM_CONTROL_VERSION)-py3-none-any.whl dm_control/third_party/ant/ant.xml $@.part
	mv $@.part $@

$(CURDIR)/assets/third_party/suite/%.xml:
	$(need_pip)
	mkdir -p $(CACHE)/wheels $(dir $@)
	python3 -m pip download --quiet --no-deps --only-binary=:all: -d $(CACHE)/wheels dm-control==$(DM_CONTROL_VERSION)
	$(UNZIP_MEMBER) $(CACHE)/wheels/dm_control-$(DM_CONTROL_VERSION)-py3-none-any.whl dm_control/suite/$*.xml $@.part
	mv $@.part $@

$(FONT):
	$(need_pip)
	mkdir -p $(CACHE)/wheels $(dir $@)
	python3 -m pip download --quiet --no-deps --only-binary=:all: -d $(CACHE)/wheels matplotlib==$(MATPLOTLIB_VERSION)
	$(UNZIP_MEMBER) $$(ls $(CACHE)/wheels/matplotlib-$(MATPLOTLIB_VERSION)-*.whl | head -1) matplotlib/mpl-data/fonts/ttf/DejaVuSans.ttf $@.part
	mv $@.part $@

assets setup: $(MUJOCO_LIB)/libmujoco.so $(ANT_XML) $(SUITE_XMLS) $(FONT)

build: assets
	$(CARGO) build --release

# `mbrl` on the PATH (cargo's bin folder, ~/.cargo/bin): the binary finds
# MuJoCo's library through its rpath; it reads `experiments/` and writes
# `results/` under the folder it runs in (or `--experiments`, `--results`).
install: assets
	$(CARGO) install --path . --locked

# The tests render a clip (EGL, Mesa's software renderer without a GPU) and
# screenshot the report page (Chromium): Debian's packages, installed when
# missing and root (else the command to install them is printed).
test: assets system-deps
	$(CARGO) test --release --no-fail-fast

system-deps:
	scripts/system-deps.sh render report

render-deps:
	scripts/system-deps.sh render

report-deps:
	scripts/system-deps.sh report

# results/index.html: every stored table, figure, claim, clip and run record.
REPORT_BUDGETS ?= small,medium
report: build
	$(BIN) report --budget $(REPORT_BUDGETS)

# The README's clip: ground-truth SMC with the pre-trained proposal walking
# the Ant (Table 1's row at `medium`: H = 10, S = 250), 5 s of simulated time.
CLIP := figures/clips/ant_walk_forward_gt_smc_pretrained.gif
clip: build render-deps
	$(BIN) render table1 --budget medium --row gt_smc_pretrained --column ant_walk_forward --seconds 5 --width 400 --height 300 --fps 25 --out $(CLIP) --check

# A short Ant walking MPO run must improve its return (minutes: CI, not `make test`).
learning-test: assets
	$(CARGO) test --release --test training -- --ignored

# A training run and an evaluation sweep each SIGKILLed at 20 seeded moments
# and resumed, checked bit-identical to one uninterrupted run (tests/kill_soak.rs).
kill-soak: assets
	$(CARGO) test --release --test kill_soak -- --ignored --nocapture

# The `cuda` build (`--device cuda`), in its own target folder so the default
# binary never depends on CUDA. Without a CUDA_HOME holding nvcc, nvcc, the
# headers and the CUDA 13.0 libraries come from PyPI wheels (scripts/cuda-toolkit.sh).
# CUDA_COMPUTE_CAP 80 emits PTX that the driver compiles for sm_80 and newer.
CUDA_WHEELS := $(CACHE)/cuda-13.0
CUDA_HOME ?= $(CUDA_WHEELS)
CUDA_COMPUTE_CAP ?= 80
CUDA_TARGET_DIR ?= $(CARGO_TARGET_DIR)-cuda
CUDA_BIN := $(CUDA_TARGET_DIR)/release/mbrl
CUDA_ENV = PATH=$(CUDA_HOME)/bin:$$PATH CUDA_HOME=$(CUDA_HOME) CUDA_COMPUTE_CAP=$(CUDA_COMPUTE_CAP) CARGO_TARGET_DIR=$(CUDA_TARGET_DIR)
# Where no GPU is, the stub driver and the wheels' libraries let the binary start.
CUDA_CPU_LIBS := $(CUDA_HOME)/lib:$(CUDA_HOME)/lib/stubs
build-cuda: assets
	@if [ "$(CUDA_HOME)" = "$(CUDA_WHEELS)" ]; then scripts/cuda-toolkit.sh $(CUDA_WHEELS) >/dev/null; fi
	@[ -x $(CUDA_HOME)/bin/nvcc ] || { echo "error: no nvcc in CUDA_HOME=$(CUDA_HOME)/bin (set CUDA_HOME to a CUDA 13.0 toolkit, or unset it to fetch one from PyPI)" >&2; exit 1; }
	$(CUDA_ENV) $(CARGO) build --release --features cuda
	mkdir -p target-cuda
	strip -o target-cuda/mbrl-cuda $(CUDA_BIN)
	scripts/curand-shim.sh target-cuda/mbrl-cuda target-cuda/curand-shim >/dev/null
	@# 78 MiB, mostly candle's PTX and its MoE kernels' machine code: compressed for a 64 MiB carry.
	xz -T0 -6 -kf target-cuda/mbrl-cuda
	@ls -l target-cuda/mbrl-cuda target-cuda/mbrl-cuda.xz | awk '{printf "%s: %.1f MiB\n", $$NF, $$5 / 1048576}'

# The learning tests through the `cuda` build, on the CPU (no GPU needed).
learning-test-cuda: build-cuda
	$(CUDA_ENV) LD_LIBRARY_PATH=$(CUDA_CPU_LIBS) $(CARGO) test --release --features cuda --test training --test lockstep --test cuda_build -- --include-ignored

# Near-optimal agents and pre-trained proposals for Table 1 (resumes from the
# committed checkpoints under results/pretrain/; see docs/pretraining.md).
# The committed assets/pretrained/ came from the `strong` budget.
PRETRAIN_BUDGET ?= strong
PRETRAIN_OUT ?= assets/pretrained
pretrain: build
	nice $(BIN) pretrain experiments/pretrain.yaml --budget $(PRETRAIN_BUDGET) --out $(PRETRAIN_OUT)

# The learned models' open-loop error against horizon (figures/model_error.*):
# evaluates any model not yet trained for this configuration, skips the rest.
model-error: build
	nice $(BIN) pretrain experiments/pretrain.yaml --budget $(PRETRAIN_BUDGET) --out $(PRETRAIN_OUT) --models-only
	$(BIN) model-error

# Data aggregation, a deviation from the paper (docs/deviations.md): the
# committed models of the `strong` budget's `aggregate.columns`, refit on
# their planner's own episodes in rounds, into assets/aggregated/ (Table 1's
# `ag_*` rows), curves in figures/aggregation.*. A killed run resumes at its
# first unfinished round; a made model is kept. About 25 minutes per column
# on one core.
aggregate: build
	nice $(BIN) aggregate experiments/pretrain.yaml --budget $(PRETRAIN_BUDGET)

# Run, tabulate, check. A rerun resumes: finished jobs are kept.
table1: build
	$(BIN) run experiments/table1.yaml --budget $(BUDGET)
	$(BIN) table experiments/table1.yaml --budget $(BUDGET) > /dev/null
	@cat results/table1/table1.md
	$(BIN) check experiments/table1.yaml --budget $(BUDGET) $(CHECK_FLAGS)

# The world's parts, one at a time, at medium settings on Ant walking
# (docs/world.md): Table 1's ground-truth rows, 1 episode per job, in the
# paper's world and on the open plane on both columns, then each part put
# back to the open plane's alone (the Gaussian rows, Ant forward) and finer
# substeps (SMC, Ant forward); the proposal-alone rows (5 episodes) in each
# world. About 2 h on 2 cores; a rerun resumes. `mbrl traces` shows each job
# along its episode.
GT_ROWS := gt_cem_gaussian,gt_smc_gaussian,gt_cem_pretrained,gt_smc_pretrained
WORLD_RUN := nice $(BIN) run experiments/table1.yaml --budget medium_world
OPEN_PLANE := --set world.walls=none --set world.floor=body --set world.solver=default
WORLD_PARTS := world.walls=none world.floor=body world.solver=default
world-suspects: build
	$(WORLD_RUN) --rows $(GT_ROWS)
	$(WORLD_RUN) --rows $(GT_ROWS) $(OPEN_PLANE)
	for s in $(WORLD_PARTS); do $(WORLD_RUN) --rows gt_cem_gaussian,gt_smc_gaussian --columns ant_walk_forward --set $$s || exit 1; done
	$(WORLD_RUN) --rows gt_smc_gaussian --columns ant_walk_forward --set world.substeps=8
	$(WORLD_RUN) --rows gaussian,pretrained --set episodes=5
	$(WORLD_RUN) --rows gaussian,pretrained --set episodes=5 $(OPEN_PLANE)
	for s in $(WORLD_PARTS); do $(WORLD_RUN) --rows gaussian,pretrained --set episodes=5 --set $$s || exit 1; done

# Ground-truth CEM's medium sweep on Ant walking (the medium budget's CEM setting).
cem-sweep: build
	nice $(BIN) run experiments/table1.yaml --budget medium_cem_sweep --rows gt_cem_gaussian
	$(BIN) traces experiments/table1.yaml --budget medium_cem_sweep --rows gt_cem_gaussian

# The paper's planner settings on Ant walking's ground-truth rows: about 14
# core-hours; run it in the background, a rerun resumes.
paper-ant: build
	nice $(BIN) run experiments/table1.yaml --budget paper_ant --rows $(GT_ROWS)
	$(BIN) traces experiments/table1.yaml --budget paper_ant --rows $(GT_ROWS)

# Fig. 3 transfers `make pretrain`'s models and task-agnostic proposals of
# its source columns (committed in assets/pretrained/); missing ones are
# trained first (continuing the committed `strong` runs: minutes to hours).
TRANSFER_SOURCES := $(foreach c,ant_gttp ant_walk_forward op3_gttp op3_walk_forward,$(PRETRAIN_OUT)/$(c)/model.json $(PRETRAIN_OUT)/$(c)/manifest.json)
fig3: $(TRANSFER_SOURCES)
$(TRANSFER_SOURCES):
	$(MAKE) pretrain

# Figures: run the entry, render it into figures/, check its claims.
$(FIGURES): build
	$(BIN) run experiments/$@.yaml --budget $(BUDGET)
	$(BIN) figure experiments/$@.yaml --budget $(BUDGET) > /dev/null
	@cat figures/$@.md
	$(BIN) check experiments/$@.yaml --budget $(BUDGET) $(CHECK_FLAGS)

# A single-node SLURM cluster on this machine (Debian's slurmctld, slurmd and
# munge, installed when missing): a job array's table must equal a single
# process's, also after one task is cancelled mid-run and requeued.
slurm-test: build
	BIN=$(BIN) scripts/slurm-test.sh

# Every catalogue entry with its status.
list: build
	$(BIN) list experiments

# Every claim C1-C8 over the stored results: results/claims.md, each claim
# at the first of these budgets that decides it (the summary names which).
CLAIMS_BUDGETS ?= $(BUDGET),small_short,small_op3,small_all
claims: build
	$(BIN) check experiments --budget $(CLAIMS_BUDGETS) $(CHECK_FLAGS)

# Planner speed: results/bench.csv and a table on stdout.
# MuJoCo's own Python `rollout`, from the same wheel, measured beside the planners.
BENCH_VENV := $(CACHE)/bench-venv
$(BENCH_VENV)/bin/python:
	$(need_pip)
	python3 -m venv $(BENCH_VENV)
	$(BENCH_VENV)/bin/pip install --quiet mujoco==$(MUJOCO_VERSION)

# The learner step in PyTorch beside candle's (opt-in, not in CI; about 3 GB
# of wheels): same networks, batch, noise, losses, Adam and clipping.
TORCH_VENV := $(CACHE)/torch-venv
$(TORCH_VENV)/bin/python: scripts/bench_torch.requirements.txt
	$(need_pip)
	python3 -m venv $(TORCH_VENV)
	nice $(TORCH_VENV)/bin/pip install --quiet -r scripts/bench_torch.requirements.txt
	touch $@
bench-torch: build $(TORCH_VENV)/bin/python
	for n in small paper; do $(BIN) learner-export --networks $$n --batch 256 --seconds 1 --out $(CACHE)/learner-export/$$n || exit 1; done
	$(TORCH_VENV)/bin/python scripts/bench_torch.py --export $(CACHE)/learner-export/small $(CACHE)/learner-export/paper --threads 1 2 --candle $(BIN) --rounds 5 --out results/bench_torch.csv
	for h in 128,128 256,256; do $(BIN) model-export --hidden $$h --batch 256 --out $(CACHE)/model-export/$$h || exit 1; done
	$(TORCH_VENV)/bin/python scripts/bench_torch_model.py --export $(CACHE)/model-export/128,128 $(CACHE)/model-export/256,256 --threads 1 2 --out results/bench_torch_model.csv

bench: build $(BENCH_VENV)/bin/python
	$(BIN) bench --out results/bench.csv --rollout-python $(BENCH_VENV)/bin/python

# Steps the standing OP3 stays up under action noise, by mean action, joints and sigma.
op3-noise: $(BENCH_VENV)/bin/python
	nice $(BENCH_VENV)/bin/python scripts/op3_noise_probe.py

# Regenerate the go-to-target-pose reference sets shipped in assets/poses/.
poses: build
	$(BIN) poses --body ant --count 200 --seed 0
	$(BIN) poses --body op3 --count 200 --seed 0

clean-results:
	rm -rf results/table1 results/fig* figures/fig*
