"""daemon.commands: one module per field subcommand of `teleopd`.

Each has configure(parser) and run(args) -> exit code.
"""
