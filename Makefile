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
# Each worker takes a test (or the tests sharing a module's swarm) at a time off a queue that starts with the
# longest (test/durations.txt, test/conftest.py), so the long runs overlap and none is left to run alone at the end.
# pytest's exit 5 (nothing collected) fails the run like any other.
TEST_WORKERS ?= 4
test: setup
	@$(PY) -m pytest test -q -p no:cacheprovider -n $(TEST_WORKERS) --dist loadgroup --no-loadscope-reorder --durations=20

bench: setup
	@$(PY) bench/bench_lockstep.py --write docs/_bench_lockstep.md && $(PY) bench/bench_modes.py --write docs/_bench_modes.md && \
	$(PY) bench/bench_core.py && $(PY) bench/bench_aco_maps.py && $(PY) bench/bench_world.py && $(PY) bench/bench_bag.py && \
	$(PY) bench/bench_swarm.py && $(PY) bench/bench_neighbours.py && $(PY) bench/cft_stress.py --write docs/_bench_cft.md && \
	$(PY) bench/bench_assembly.py && $(PY) bench/bench_assembly.py --slope --append && \
	$(PY) bench/bench_assembly.py --scenario slope_group --layer5 on --counts 8 10 12 --seeds 5 --until 250 --jobs 2 --append && \
	$(PY) bench/bench_assembly.py --scenario slope --layer5 on --counts 14 --seeds 5 --until 300 --jobs 2 --append && \
	$(PY) bench/bench_assembly.py --processes --counts 4 6 8 --seeds 5 --append && $(PY) bench/bench_assembly.py --processes --seeds 10 --scenario gap_narrow --append && \
	$(PY) bench/bench_assembly.py --processes --scenario slope_group --counts 8 10 12 --seeds 5 --until 250 --append && \
	$(PY) bench/bench_assembly.py --processes --scenario slope --counts 14 --seeds 5 --until 300 --real-time-factor 1.0 --append && \
	$(PY) bench/bench_transport.py && $(PY) bench/bench_discovery.py && $(PY) bench/bench_convert.py && $(PY) bench/bench_auth.py && $(PY) bench/bench_soak.py && $(PY) bench/bench_relay.py && \
	$(PY) bench/bench_test_timings.py --doc docs/_bench_test_timings.md && \
	$(PY) tools/benchmarks_md.py

# the recording kept in bags/ (default scenario, sensors left out to keep it small)
bag: setup
	@$(PY) -m collabots_ros.swarm --demo --record bags/default_demo.mcap --out out/bag \
	  --record-exclude '/robot_*/proximity' --record-exclude '/robot_*/light' --record-exclude '/robot_*/ground'

clean:
	rm -rf .venv build bags/_scratch
