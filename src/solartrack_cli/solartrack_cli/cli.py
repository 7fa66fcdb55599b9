"""
Run the ``solartrack`` command, which dispatches to subcommands provided by other modules.

A subcommand is a module named in :data:`SUBCOMMANDS` that provides:

- a module docstring whose first line is the subcommand's one-line help (the whole docstring is
  its ``--help`` description);
- ``add_arguments(parser)``, which declares the subcommand's arguments on an
  :class:`argparse.ArgumentParser`;
- ``run(args)``, which does the work with the parsed :class:`argparse.Namespace` and returns the
  exit status (``None`` counts as 0).

Only the module of the subcommand being run is imported. ``solartrack --help`` reads the other
modules' docstrings from their source files without importing them, because pvlib, pandas and
numba take seconds to import.

Exit status: what ``run`` returns; 2 for an argument error, reported on one line of stderr
(``solartrack sun: error: argument --lat: ...``), and for a ``ValueError`` subclass defined in a
solartrack package (an invalid configuration) escaping ``run``; 1 when a subcommand's module
cannot be loaded (one line on stderr, no traceback); 130 when interrupted with Ctrl-C.
"""

import argparse
import ast
import importlib
import importlib.metadata
import importlib.util
import inspect
import os
import sys

#: ``(name, module)`` of every subcommand, in the order ``solartrack --help`` lists them.
SUBCOMMANDS = (
    ('sun', 'solartrack_ephemeris.cli'),
    ('simulate', 'solartrack_engine.simulate'),
    ('compare', 'solartrack_report.compare'),
    ('sweep', 'solartrack_studies.command'),
    ('up', 'solartrack_bringup.up'),
    ('record', 'solartrack_bag.commands.record'),
    ('play', 'solartrack_bag.commands.play'),
    ('bag', 'solartrack_bag.commands.bag'),
    ('replay', 'solartrack_engine.replay'),
    ('board', 'solartrack_sim.link.virtual_board'),
)

PROG = 'solartrack'
EXIT_LOAD_ERROR = 1
EXIT_USAGE = 2
EXIT_INTERRUPTED = 130

# Attribute of the parsed namespace that holds the subcommand's name.
_COMMAND_DEST = 'solartrack_command'


class ArgumentParser(argparse.ArgumentParser):
    """
    Parse arguments and report an error on one line.

    argparse prints the usage before the message; one ``<prog>: error: <message>`` line on
    stderr, exit status 2, reads better in logs and in CI output. Subparsers inherit the class.
    """

    def error(self, message):
        """
        Print ``<prog>: error: <message>`` on one line of stderr and exit with status 2.

        Parameters
        ----------
        message : str
            What is wrong with the arguments.

        """
        one_line = ' '.join(str(message).splitlines())
        self.exit(EXIT_USAGE, f'{self.prog}: error: {one_line}\n')


def package_version():
    """
    Return the installed version of solartrack_cli (every package shares it).

    Returns
    -------
    str
        The version, or ``'unknown'`` when the package is not installed (run from a source
        tree).

    """
    try:
        return importlib.metadata.version('solartrack_cli')
    except importlib.metadata.PackageNotFoundError:
        return 'unknown'


def module_source_path(module_name):
    """
    Locate the source file of a module without importing it or its parent packages.

    Parameters
    ----------
    module_name : str
        Dotted module name, e.g. ``'solartrack_ephemeris.cli'``.

    Returns
    -------
    str or None
        Path of the module's ``.py`` file (or its package's ``__init__.py``), or None when it
        cannot be found.

    """
    top, *rest = module_name.split('.')
    try:
        spec = importlib.util.find_spec(top)
    except (ImportError, ValueError):
        return None
    if spec is None:
        return None
    if not rest:
        return spec.origin if spec.origin and spec.origin.endswith('.py') else None
    directories = list(spec.submodule_search_locations or [])
    for depth, part in enumerate(rest):
        last = depth == len(rest) - 1
        next_directories = []
        for directory in directories:
            candidate_dir = os.path.join(directory, part)
            init = os.path.join(candidate_dir, '__init__.py')
            if last:
                candidate_file = candidate_dir + '.py'
                if os.path.isfile(candidate_file):
                    return candidate_file
                if os.path.isfile(init):
                    return init
            elif os.path.isfile(init):
                next_directories.append(candidate_dir)
        directories = next_directories
    return None


def module_summary(module_name):
    """
    Return the first line of a module's docstring, read from its source without importing it.

    Parameters
    ----------
    module_name : str
        Dotted module name.

    Returns
    -------
    str
        The first docstring line, or a parenthesised note when the module is missing or has no
        docstring.

    """
    path = module_source_path(module_name)
    if path is None:
        return f'(not installed: {module_name})'
    try:
        with open(path, encoding='utf-8') as source:
            docstring = ast.get_docstring(ast.parse(source.read(), path))
    except (OSError, SyntaxError, ValueError) as exc:
        return f'(unreadable: {module_name}: {type(exc).__name__})'
    if not docstring:
        return '(no description)'
    return docstring.splitlines()[0].strip()


def selected_subcommand(argv, names):
    """
    Find which subcommand the arguments select, before parsing them.

    The top-level options take no values, so the first argument that is not an option is the
    subcommand.

    Parameters
    ----------
    argv : sequence of str
        The command line without the program name.
    names : collection of str
        The known subcommand names.

    Returns
    -------
    str or None
        The selected name, or None when there is none or it is unknown (argparse then reports
        the error).

    """
    for arg in argv:
        if arg == '--':
            return None
        if not arg.startswith('-'):
            return arg if arg in names else None
    return None


def load_subcommand(module_name):
    """
    Import a subcommand module and check that it follows the subcommand protocol.

    Parameters
    ----------
    module_name : str
        Dotted module name.

    Returns
    -------
    module
        The imported module.

    Raises
    ------
    TypeError
        If the module lacks a callable ``add_arguments`` or ``run``.

    """
    module = importlib.import_module(module_name)
    missing = [name for name in ('add_arguments', 'run')
               if not callable(getattr(module, name, None))]
    if missing:
        raise TypeError(f'module {module_name} does not define {" and ".join(missing)}()')
    return module


def _is_solartrack_value_error(exc):
    """Tell whether an exception is a ValueError subclass defined by a solartrack package."""
    if not isinstance(exc, ValueError):
        return False
    return type(exc).__module__.split('.')[0].startswith('solartrack_')


def build_parser():
    """
    Build the top-level parser, without subcommands.

    Returns
    -------
    ArgumentParser
        The parser with ``--version``.

    """
    parser = ArgumentParser(
        prog=PROG,
        description=('Solar tracking with adaptive ADRC (Palomino-Resendiz et al., Mathematics '
                     '2021, doi:10.3390/math9222871): sun reference, simulation, comparison.'),
        epilog=f'Run "{PROG} COMMAND --help" for the options of a command.',
    )
    parser.add_argument('--version', action='version', version=f'{PROG} {package_version()}')
    return parser


def main(argv=None, subcommands=SUBCOMMANDS):
    """
    Run the ``solartrack`` command.

    Parameters
    ----------
    argv : sequence of str, optional
        The command line without the program name; ``sys.argv[1:]`` when None.
    subcommands : sequence of tuple of (str, str), optional
        ``(name, module)`` pairs to offer; :data:`SUBCOMMANDS` when not given.

    Returns
    -------
    int
        The exit status.

    """
    argv = list(sys.argv[1:] if argv is None else argv)
    names = [name for name, _ in subcommands]
    selected = selected_subcommand(argv, names)

    parser = build_parser()
    commands = parser.add_subparsers(
        dest=_COMMAND_DEST, metavar='COMMAND', title='commands', required=True)
    loaded = {}
    for name, module_name in subcommands:
        if name != selected:
            commands.add_parser(name, help=module_summary(module_name))
            continue
        try:
            module = load_subcommand(module_name)
            description = inspect.getdoc(module) or ''
            summary = description.splitlines()[0] if description else ''
            subparser = commands.add_parser(
                name, help=summary, description=description,
                formatter_class=argparse.RawDescriptionHelpFormatter)
            module.add_arguments(subparser)
        except Exception as exc:  # any failure to load is reported on one line, not a traceback
            hint = ' (is the workspace set up? run "make setup")' if isinstance(
                exc, ImportError) else ''
            reason = ' '.join(f'{type(exc).__name__}: {exc}'.splitlines())
            print(f'{PROG}: error: cannot load the "{name}" command from {module_name}: '
                  f'{reason}{hint}', file=sys.stderr)
            return EXIT_LOAD_ERROR
        loaded[name] = module

    args = parser.parse_args(argv)
    name = getattr(args, _COMMAND_DEST)
    try:
        status = loaded[name].run(args)
    except KeyboardInterrupt:
        return EXIT_INTERRUPTED
    except ValueError as exc:
        if not _is_solartrack_value_error(exc):
            raise
        message = ' '.join(str(exc).splitlines())
        print(f'{PROG} {name}: error: {message}', file=sys.stderr)
        return EXIT_USAGE
    return 0 if status is None else int(status)


if __name__ == '__main__':
    sys.exit(main())


def output_directory(option, path):
    """
    Create an output directory (and its parents) or fail with the one-line argument error.

    Parameters
    ----------
    option : str
        The option that named it (``'--out'``).
    path : path-like
        The directory.

    Returns
    -------
    pathlib.Path
        The directory, now existing.

    Raises
    ------
    solartrack_cli.errors.ArgumentError
        If it exists as something else or cannot be created (a file on the way, no
        permission), naming the path and the reason.

    """
    from pathlib import Path

    from solartrack_cli.errors import ArgumentError

    directory = Path(path)
    if directory.exists() and not directory.is_dir():
        raise ArgumentError(option, f'{directory} exists and is not a directory')
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise ArgumentError(option, f'cannot create {directory}: '
                            f'{error.strerror or error}') from None
    return directory
