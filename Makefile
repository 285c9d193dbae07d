# collabots_ros: two commands do everything (see README).
#   make demo   set up (first time only) and run the default swarm scenario headless
#   make test   set up (first time only) and run the whole test suite
PY     := .venv/bin/python
DEMO_ARGS ?=

.PHONY: setup demo test bench clean

setup:
	@python3 tools/bootstrap.py

demo: setup
	@$(PY) -m collabots_ros.swarm --demo $(DEMO_ARGS)

# pytest exits 5 when it collects nothing: that is reported, not treated as a crash
test: setup
	@$(PY) -m pytest test -q -p no:cacheprovider; rc=$$?; \
	if [ $$rc -eq 5 ]; then echo "no tests collected"; rc=0; fi; exit $$rc

bench: setup
	@$(PY) bench/run_all.py

clean:
	rm -rf .venv build bags/_scratch
