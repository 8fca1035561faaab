# One command runs the main job, one runs the tests; each builds the venv first when needed.
#   make run     the whole ROS 2 graph on the default world (sim, critic, controller)
#   make test    the test suite (what CI runs); each clean-shutdown case is tried 4 times
#                (each uhlm-graph one 2 times: a whole graph run per try)
#   make stress  the repeated tests (marker `repeats`: SIGINT and SIGTERM to each node and to
#                uhlm-graph, SIGKILL of the save loop) at the full count: STRESS_TRIES=20 tries
#                of each shutdown case, 48 kills
VENV    ?= .venv
PYTHON  ?= python3
PY      := $(VENV)/bin/python
PIP     := $(PY) -m pip --disable-pip-version-check
DEPS    := $(VENV)/.deps-installed
PKG     := $(VENV)/.pkg-installed
SOURCES := $(shell find uhlm_ros sim_node msg_docs resource viz -type f \
             \( -name '*.py' -o -name '*.yaml' -o -name '*.md' -o -name '*.json' \
                -o -path 'resource/*' \) \
             -not -path '*/__pycache__/*' 2>/dev/null) setup.py setup.cfg package.xml LICENSE
RUN_ARGS ?=
TEST_ARGS ?=
EXP_ARGS ?=

STRESS_TRIES ?= 20
STRESS_ARGS ?=

.PHONY: run test stress install demo bench experiments clean fuzz

run: $(PKG)
	$(VENV)/bin/uhlm-graph $(RUN_ARGS)

test: $(PKG)
	$(PY) -m pytest $(TEST_ARGS)

stress: $(PKG)
	UHLM_SHUTDOWN_TRIES=$(STRESS_TRIES) UHLM_KILL_TRIES=48 $(PY) -m pytest -p no:cacheprovider -m repeats $(STRESS_ARGS)

demo: $(PKG)
	$(VENV)/bin/uhlm-demo

experiments: $(PKG)
	$(VENV)/bin/uhlm-experiments $(EXP_ARGS)

bench: $(PKG)
	$(PY) benchmarks/bench_mlp_art_rl.py
	$(PY) benchmarks/bench_sim.py
	$(PY) benchmarks/bench_graph.py
	$(PY) benchmarks/bench_idle.py
	$(PY) benchmarks/bench_rules.py
	$(PY) benchmarks/bench_learners.py
	$(PY) benchmarks/bench_gym.py
	$(PY) benchmarks/bench_sweep.py --quick

install: $(PKG)

# The optional [sb3] extra (Stable-Baselines3 and CPU torch) for the sample-efficiency study's
# deep-RL baselines; `make test` then also runs the marked test of a tiny SB3 cell.
.PHONY: sb3
sb3: $(PKG)
	$(PIP) install -q -r requirements-sb3.txt

# Fuzz suite, long profile: FUZZ_EXAMPLES examples per entry point from FUZZ_SEED
# (printed; `make fuzz FUZZ_SEED=N` replays a run). The normal `make test` runs the quick,
# derandomized profile of the same suite.
ifndef FUZZ_SEED
FUZZ_SEED := $(shell date +%s)
endif
FUZZ_EXAMPLES ?= 10000
FUZZ_ARGS ?=
fuzz: $(PKG)
	@echo "fuzz: seed $(FUZZ_SEED), $(FUZZ_EXAMPLES) examples per entry point"
	UHLM_FUZZ_PROFILE=long UHLM_FUZZ_SEED=$(FUZZ_SEED) UHLM_FUZZ_EXAMPLES=$(FUZZ_EXAMPLES) \
	  $(PY) -m pytest -p no:cacheprovider --timeout=0 --hypothesis-show-statistics test/fuzz $(FUZZ_ARGS)

# colcon build (plain and --symlink-install), `ros2 run` checks and colcon test in scratch
# workspaces (.ci/colcon). Uninstalls the pip copy first; the next make target reinstalls it.
.PHONY: colcon
colcon: $(DEPS)
	bash .ci/colcon

$(DEPS): requirements.txt
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q -r requirements.txt
	touch $@

# A regular (non-editable) install: pip puts data_files (ament index marker, `ros2 run`
# wrappers in lib/uhlm_ros) only there. Re-done whenever a source file changes.
$(PKG): $(DEPS) $(SOURCES)
	$(PIP) install -q --no-deps --no-build-isolation --force-reinstall .
	rm -rf build *.egg-info
	touch $@

clean:
	rm -rf $(VENV) build *.egg-info
