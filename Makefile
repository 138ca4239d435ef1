# Entry points; each target sets everything up from nothing first (scripts/setup.sh is a
# quick no-op when nothing changed).
.PHONY: setup test lint pytest experiment reproduce bench benchmark clean

setup:
	@bash scripts/setup.sh

lint: setup
	@scripts/in_env ruff check .

pytest: setup
	@scripts/in_env python -m pytest

# The README's test command: set-up, lint, the whole suite (scripts/test_suite: the
# timing-sensitive real-time tests, marker `serial`, at normal priority, and beside them the
# rest on TEST_WORKERS pytest-xdist workers at nice 19). Last line: the suite's wall time.
TEST_WORKERS ?= 4
test: setup
	@scripts/in_env ruff check .
	@scripts/test_suite $(TEST_WORKERS)

# The README's main command: the paper's Fig. 7 protocol through the ROS nodes (lockstep),
# one recorded bag per controller, analysed; report in reports/experiment.
experiment: setup
	@scripts/in_env ros2 run mrfob_tools experiment --out reports/experiment

# The offline (no ROS) reproduction of the paper's simulations, Figs. 4, 5 and 7.
reproduce: setup
	@scripts/in_env ros2 run mrfob_tools reproduce --out reports/offline

# docs/benchmarks.md, generated: benchmarks/run_all.py runs each benchmark with its --json
# into reports/bench, then benchmarks/report.py writes the page, its header the commit, the
# time of the run and the machine; about 50 min here, ten of them the soak beside hogs.
# QUICK=1: each briefly and none beside CPU hogs, the page in reports/bench/benchmarks.md
# marked quick mode (a check of the generator, not results).
# BENCH_ARGS passes more to run_all.py (e.g. --only realtime, --note TEXT).
bench: setup
	@scripts/in_env python benchmarks/run_all.py $(if $(filter-out 0,$(QUICK)),--quick) $(BENCH_ARGS)

benchmark: bench

clean:
	rm -rf build install log .venv
