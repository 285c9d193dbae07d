"""The swarm launcher (`swarm`, collabots_ros/swarm.py): config.py (RunConfig, a run's typed configuration),
command_line.py (argv -> RunConfig), plan.py (the inputs checked, the processes' commands), children.py (the
processes started, restarted, stopped), loop.py (the loop functions: stop rules, kills, the wedge watch),
results.py (SwarmResult, result.json) and run.py (Swarm: one run from start to results)."""
