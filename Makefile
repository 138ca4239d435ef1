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

# The README's main command. Until the ROS experiment runner exists, it runs the offline
# reproduction of the paper's simulations.
experiment: setup
	@scripts/in_env ros2 run mrfob_tools reproduce --out reports/offline

reproduce: experiment

benchmark: setup
	@scripts/in_env python benchmarks/bench_core.py

clean:
	rm -rf build install log .venv
