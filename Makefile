# fem_cell: the two commands of the README, and a few helpers.
#   make demo   -- the circle scene, default method; writes out_demo/, its PNGs and crawl.gif
#   make test   -- the test suite (the default tier, on every core: pytest-xdist)
# Each first sets up whatever is missing, by one of two install routes (docs/install.md):
#   ROUTE=debian -- Debian 12's python3-dolfinx 0.5.2 (apt, root) and the venv .venv (.ci/setup.sh);
#   ROUTE=wheel  -- no root: a Python >= 3.12 venv $(VENV_CURRENT) with DOLFINx 0.11 from the PyPI wheel,
#                   pinned by constraints-wheel.txt (.ci/setup_current.sh).
# Without ROUTE, .ci/route.sh picks: debian where python3-dolfinx is installed or apt can install it as
# root, else wheel. Set-up is idempotent (a second or two when everything is in place) and ends with
# `fem-cell warmup --if-needed`, which compiles the numba kernels and FE forms once.
# Also:
#   make test-slow            -- the long verification tier
#   make test-dolfinx-current -- the default tier on the wheel route's DOLFINx 0.11, whatever ROUTE is
#   make test-debian13        -- the FE tier on Debian 13's DOLFINx 0.9, in a debootstrap chroot (root)
VENV   ?= .venv
VENV_CURRENT ?= .venv-dolfinx-current
export VENV_CURRENT
ROUTE  ?= $(shell bash .ci/route.sh)
ifeq ($(ROUTE),debian)
BIN    := $(VENV)/bin
SETUP  := bash .ci/setup.sh
else ifeq ($(ROUTE),wheel)
BIN    := $(VENV_CURRENT)/bin
SETUP  := bash .ci/setup_current.sh
else
$(error ROUTE=$(ROUTE): the install route is debian (apt, root) or wheel (Python >= 3.12, no root))
endif
PYTEST_ARGS ?=
# pytest-xdist workers of `make test` (auto: one per core; 0: in this process)
TEST_JOBS ?= auto

.PHONY: setup demo test test-slow test-dolfinx-current test-debian13 bench bench-versions studies docs docs-soak \
	docs-bench FORCE clean

setup:
	@$(SETUP)

# The default method of `make demo` (FE; DEMO_METHOD=fd runs the paper's FD reference).
DEMO_METHOD ?= fe

demo: setup
	$(BIN)/fem-cell run demos/scenes/circle.toml --method $(DEMO_METHOD) --out out_demo --set output.view=true

# pytest from the venv's script: on the wheel route the installed package, not this tree, is imported.
test: setup
	@$(BIN)/python -P -c "import fem_cell.fe.dolfinx_compat as c, fem_cell; print('make test: route $(ROUTE), DOLFINx', c.dolfinx.__version__, 'fem_cell from', fem_cell.__file__)"
	$(BIN)/pytest -n $(TEST_JOBS) --dist worksteal $(PYTEST_ARGS)

test-slow: setup
	$(BIN)/pytest -n $(TEST_JOBS) --dist worksteal -m slow $(PYTEST_ARGS)

test-dolfinx-current:
	@$(MAKE) --no-print-directory test ROUTE=wheel

# Debian 13's python3-dolfinx 0.9 in a trixie chroot (needs root; about 1.5 GB in /var/tmp/fem_cell-debian13).
test-debian13:
	@bash .ci/debian13.sh

# Every benchmark with the arguments of `make docs-bench` (below), printing to the terminal.
bench: setup
	@$(foreach n,$(BENCHES),echo "== $(strip benchmarks/$(n).py $(BENCH_ARGS_$(n)))" && \
	    $(BIN)/python benchmarks/$(n).py $(BENCH_ARGS_$(n)) &&) true

# The four studies at their default size (hours on one core: the work-precision study runs every family to
# T = 1.5; each study's runs and their wall_s in docs/studies/NAME/*.csv); results in docs/studies/.
STUDY_SCENE ?= demos/scenes/circle.toml
studies: setup
	@for s in convergence work-precision stability long-time; do \
	    echo "== fem-cell study $$s $(STUDY_SCENE)"; \
	    t0=$$(date +%s); $(BIN)/fem-cell study $$s $(STUDY_SCENE) --out docs/studies/$$s || exit 1; \
	    echo "   $$s: $$(( $$(date +%s) - t0 )) s"; \
	done

# Every table and figure in docs/ that a script writes, regenerated in place:
#   docs/studies/{convergence,work-precision,stability,long-time}/  the four studies (`make studies`)
#   docs/img/soak/soak.{csv,md,png}   benchmarks/soak.py: SOAK_STEPS remeshes in one process (100000: hours;
#                                     a shorter SOAK_STEPS overwrites the committed 100000-step soak)
#   docs/bench/bench_*.md             the stdout of each benchmarks/bench_*.py (`make docs-bench`)
# docs/performance.md quotes these files; after `make docs`, `git diff docs/` shows what moved.
SOAK_STEPS ?= 100000
docs: studies docs-soak docs-bench

docs-soak: setup
	$(BIN)/python benchmarks/soak.py --steps $(SOAK_STEPS) --out docs/img/soak

# docs/bench/NAME.md for each NAME in BENCHES (default: every benchmarks/bench_*.py): a header line (the
# command, the date, the cores this process may use, the load average) and the script's stdout, written
# to NAME.md.tmp and renamed when the script succeeded. BENCH_ARGS_NAME are the script's arguments: none
# (its defaults) except where the defaults measure nothing. One file alone: `make docs/bench/bench_fd.md`.
BENCHES ?= $(patsubst benchmarks/%.py,%,$(wildcard benchmarks/bench_*.py))
BENCH_ARGS_bench_fe_coupling ?= --settled
# the decorations that matter, each in its own process from an empty cache (about 20 min)
BENCH_ARGS_bench_compile ?= --rounds 2 --variants as-is inline error-numpy opt2 no-vec
docs-bench: $(patsubst %,docs/bench/%.md,$(BENCHES))

docs/bench/%.md: benchmarks/%.py FORCE | setup
	@mkdir -p docs/bench
	@echo "== $(strip $< $(BENCH_ARGS_$*)) > $@"
	@{ echo "\`$(BIN)/python $(strip $< $(BENCH_ARGS_$*))\` ($$(date -u +%F), $$(nproc) cores, load $$(cut -d' ' -f1 /proc/loadavg))"; \
	   echo; $(BIN)/python $< $(BENCH_ARGS_$*); } > $@.tmp && mv $@.tmp $@

FORCE:

# The circle scene to T = 0.1 on every installed DOLFINx (this venv, $(VENV_CURRENT), the trixie chroot).
bench-versions: setup
	$(BIN)/python benchmarks/versions.py

clean:
	rm -rf build out_* .pytest_cache
