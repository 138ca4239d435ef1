# Entry points; each target sets everything up from nothing first (scripts/setup.sh is a
# quick no-op when nothing changed).
.PHONY: setup test lint pytest experiment reproduce benchmark clean

setup:
	@bash scripts/setup.sh

lint: setup
	@scripts/in_env ruff check .

pytest: setup
	@scripts/in_env python -m pytest

# The README's test command: set-up, lint, the whole suite.
test: setup
	@scripts/in_env ruff check .
	@scripts/in_env python -m pytest

# The README's main command: the paper's Fig. 7 protocol through the ROS nodes (lockstep),
# one recorded bag per controller, analysed; report in reports/experiment.
experiment: setup
	@scripts/in_env ros2 run mrfob_tools experiment --out reports/experiment

# The offline (no ROS) reproduction of the paper's simulations, Figs. 4, 5 and 7.
reproduce: setup
	@scripts/in_env ros2 run mrfob_tools reproduce --out reports/offline

benchmark: setup
	@scripts/in_env python benchmarks/bench_core.py
	@scripts/in_env python benchmarks/bench_bag.py
	@scripts/in_env python benchmarks/bench_nodes.py

clean:
	rm -rf build install log .venv
