"""The ``solartrack record``, ``solartrack play`` and ``solartrack bag`` subcommands."""
