"""lab.commands: one module per lab subcommand of `teleopd` (the plugin table's
``teleopd.commands``).

Each has HELP, configure(parser) and run(args) -> exit code.
"""
