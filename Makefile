# collabots_ros: two commands do everything (see README).
#   make demo   set up (first time only) and run the default swarm scenario headless
#   make test   set up (first time only) and run the whole test suite
PY     := .venv/bin/python
DEMO_ARGS ?=

.PHONY: setup demo test bench bag clean

setup:
	@python3 tools/bootstrap.py

demo: setup
	@$(PY) -m collabots_ros.swarm --demo $(DEMO_ARGS)

# four workers: the integration tests isolate themselves (a ROS domain each, 127.0.0.1 only) and the
# multi-process ones run in lockstep, so load changes their speed and not their outcome (docs/lockstep.md).
# Each worker takes one test at a time off a queue that starts with the longest (test/durations.txt,
# test/conftest.py), so the long runs overlap and none is left to run alone at the end.
# pytest's exit 5 (nothing collected) fails the run like any other.
TEST_WORKERS ?= 4
test: setup
	@$(PY) -m pytest test -q -p no:cacheprovider -n $(TEST_WORKERS) --maxschedchunk 1 --durations=20

# every benchmark (python -m bench.<script> from this directory), each snippet stamped with its command and
# commit, then docs/benchmarks.md assembled from them; the list is tools/benchmarks_md.py's SECTIONS. Idle machine.
bench: setup
	@$(PY) tools/benchmarks_md.py --run

# the recording kept in bags/ (default scenario, sensors left out to keep it small)
bag: setup
	@$(PY) -m collabots_ros.swarm --demo --record bags/default_demo.mcap --out out/bag \
	  --record-exclude '/robot_*/proximity' --record-exclude '/robot_*/light' --record-exclude '/robot_*/ground'

clean:
	rm -rf .venv build bags/_scratch
