"""daemon.commands: one module per `teleopd` subcommand, each with configure(parser) and run(args) -> exit code."""
