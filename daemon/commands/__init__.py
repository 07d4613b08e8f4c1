"""daemon.commands: one module per `teleopd` subcommand.

Each has configure(parser) and run(args) -> exit code.
"""
