"""
The ``solartrack`` umbrella command and what its subcommands share.

:mod:`solartrack_cli.cli` finds each subcommand in the package that does the work, by module
name, and imports only the one being run. :mod:`solartrack_cli.errors` holds the errors every
subcommand raises for bad input (one line, exit 2). This package imports no other solartrack
package.
"""
