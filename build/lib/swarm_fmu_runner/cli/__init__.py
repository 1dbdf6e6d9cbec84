"""The command-line tools: ``swarm-run`` (swarm_run.py) and ``swarm-fmu`` (swarm_fmu.py, one
module per subcommand in commands/)."""
