"""
Test the ``solartrack`` umbrella command with small fake subcommand modules.

The fake modules live in a temporary package ``solartrack_fakecmds`` so the real subcommands
(written elsewhere) are not needed; the last tests run the installed console script.
"""

import json
import os
import subprocess
import sys
import textwrap
from xml.etree import ElementTree

import pytest
from solartrack_cli import cli

FAKE_PACKAGE = 'solartrack_fakecmds'
FAKE_MODULES = {
    '__init__': '"""Fake subcommands for the umbrella tests."""\n',
    'good': '''
        """
        Say where the sun is for a site (fake).

        Longer text that only the subcommand's own --help shows.
        """

        def add_arguments(parser):
            parser.add_argument('--lat', type=float, required=True, help='latitude [deg]')
            parser.add_argument('--status', type=int, default=None)

        def run(args):
            print(f'lat={args.lat}')
            return args.status
        ''',
    'heavy': '''
        """Pretend to import something slow (fake)."""

        raise AssertionError('heavy was imported')
        ''',
    'broken': '''
        """Fail while importing (fake)."""

        raise RuntimeError('cannot find the ephemeris tables')
        ''',
    'noproto': '''
        """Define no subcommand functions (fake)."""
        ''',
    'nodoc': """
        def add_arguments(parser):
            pass

        def run(args):
            return 0
        """,
    'errors': '''
        """Raise errors from run (fake)."""

        class ConfigError(ValueError):
            pass

        def add_arguments(parser):
            parser.add_argument('kind')

        def run(args):
            if args.kind == 'config':
                raise ConfigError("latitude_rad = 2.0 outside [-pi/2, pi/2]\\nsecond line")
            if args.kind == 'value':
                raise ValueError('a bug, not a user error')
            raise KeyboardInterrupt
        ''',
}
TABLE = tuple((name, f'{FAKE_PACKAGE}.{name}')
              for name in ('good', 'heavy', 'broken', 'noproto', 'nodoc', 'errors'))
TABLE += (('missing', 'solartrack_nonexistent_pkg.cli'),)


@pytest.fixture(scope='module')
def fake_package_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp('fakecmds')
    package = root / FAKE_PACKAGE
    package.mkdir()
    for name, source in FAKE_MODULES.items():
        (package / f'{name}.py').write_text(textwrap.dedent(source).lstrip(), encoding='utf-8')
    return root


@pytest.fixture
def fake(fake_package_dir, monkeypatch):
    """Put the fake package on sys.path, unimported."""
    monkeypatch.syspath_prepend(str(fake_package_dir))
    for name in list(sys.modules):
        if name == FAKE_PACKAGE or name.startswith(FAKE_PACKAGE + '.'):
            del sys.modules[name]
    yield
    for name in list(sys.modules):
        if name == FAKE_PACKAGE or name.startswith(FAKE_PACKAGE + '.'):
            del sys.modules[name]


def invoke(capsys, *argv):
    """Run the umbrella on the fake table; return (exit status, stdout, stderr)."""
    try:
        status = cli.main(list(argv), subcommands=TABLE)
    except SystemExit as exc:
        status = exc.code
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def test_help_lists_subcommands_with_docstring_first_lines_without_importing(fake, capsys):
    status, out, err = invoke(capsys, '--help')
    assert status == 0 and err == ''
    assert 'Say where the sun is for a site (fake).' in out
    assert 'Pretend to import something slow (fake).' in out
    assert 'Fail while importing (fake).' in out
    assert '(no description)' in out  # nodoc
    assert '(not installed: solartrack_nonexistent_pkg.cli)' in out
    assert 'Longer text' not in out
    imported = [name for name in sys.modules if name.startswith(FAKE_PACKAGE + '.')]
    assert imported == []


def test_running_one_subcommand_imports_only_its_module(fake, capsys):
    status, out, _ = invoke(capsys, 'good', '--lat', '19.12')
    assert (status, out) == (0, 'lat=19.12\n')
    assert f'{FAKE_PACKAGE}.good' in sys.modules
    assert f'{FAKE_PACKAGE}.heavy' not in sys.modules


def test_subcommand_help_shows_its_docstring_and_arguments(fake, capsys):
    status, out, _ = invoke(capsys, 'good', '--help')
    assert status == 0
    assert out.startswith('usage: solartrack good [-h] --lat LAT')
    assert 'Longer text that only the subcommand' in out
    assert 'latitude [deg]' in out


@pytest.mark.parametrize(('argv', 'expected'), [
    (('good', '--lat', 'north'),
     "solartrack good: error: argument --lat: invalid float value: 'north'\n"),
    (('good',), 'solartrack good: error: the following arguments are required: --lat\n'),
    (('good', '--lat', '1', '--bogus'), 'solartrack: error: unrecognized arguments: --bogus\n'),
    (('nosuch',), "solartrack: error: argument COMMAND: invalid choice: 'nosuch' (choose from "
                  "'good', 'heavy', 'broken', 'noproto', 'nodoc', 'errors', 'missing')\n"),
    ((), 'solartrack: error: the following arguments are required: COMMAND\n'),
])
def test_argument_errors_are_one_line_with_status_2(fake, capsys, argv, expected):
    status, out, err = invoke(capsys, *argv)
    assert (status, out, err) == (2, '', expected)


@pytest.mark.parametrize(('name', 'fragment'), [
    ('broken', 'from solartrack_fakecmds.broken: RuntimeError: cannot find the ephemeris tables'),
    ('noproto', 'module solartrack_fakecmds.noproto does not define add_arguments and run()'),
    ('missing', "ModuleNotFoundError: No module named 'solartrack_nonexistent_pkg' (is the "
                'workspace set up? run "make setup")'),
])
def test_a_subcommand_that_cannot_load_is_one_line_with_status_1(fake, capsys, name, fragment):
    status, out, err = invoke(capsys, name, '--help')
    assert status == 1 and out == ''
    assert err.count('\n') == 1 and 'Traceback' not in err
    assert err.startswith(f'solartrack: error: cannot load the "{name}" command ')
    assert fragment in err


@pytest.mark.parametrize(('argv', 'status'), [
    (('good', '--lat', '0'), 0),                   # run() returned None
    (('good', '--lat', '0', '--status', '3'), 3),  # run()'s status is the exit status
])
def test_exit_status_is_what_run_returns(fake, capsys, argv, status):
    assert invoke(capsys, *argv)[0] == status


def test_config_error_of_a_solartrack_package_is_a_one_line_usage_error(fake, capsys):
    status, _, err = invoke(capsys, 'errors', 'config')
    assert status == 2
    assert err == ('solartrack errors: error: latitude_rad = 2.0 outside [-pi/2, pi/2] '
                   'second line\n')


def test_other_value_errors_keep_their_traceback(fake, capsys):
    with pytest.raises(ValueError, match='a bug, not a user error'):
        cli.main(['errors', 'value'], subcommands=TABLE)


def test_ctrl_c_exits_130(fake, capsys):
    assert invoke(capsys, 'errors', 'interrupt')[0] == 130


def test_version_is_the_package_xml_version(repo_root, capsys):
    xml = os.path.join(repo_root, 'src', 'solartrack_cli', 'package.xml')
    version = ElementTree.parse(xml).getroot().findtext('version')
    status, out, _ = invoke(capsys, '--version')
    assert (status, out) == (0, f'solartrack {version}\n')


def test_sun_is_registered_to_the_ephemeris_module():
    assert ('sun', 'solartrack_ephemeris.cli') in cli.SUBCOMMANDS
    names = [name for name, _ in cli.SUBCOMMANDS]
    assert len(names) == len(set(names))


def test_module_source_path_finds_nested_modules_without_importing(fake):
    path = cli.module_source_path(f'{FAKE_PACKAGE}.heavy')
    assert path.endswith(os.path.join(FAKE_PACKAGE, 'heavy.py'))
    assert cli.module_source_path(FAKE_PACKAGE).endswith('__init__.py')
    assert cli.module_source_path(f'{FAKE_PACKAGE}.nope') is None
    assert cli.module_source_path('solartrack_nonexistent_pkg.cli') is None
    assert FAKE_PACKAGE not in sys.modules


def test_installed_console_script_help_imports_nothing_but_the_standard_library(tmp_path):
    """
    ``solartrack --help`` stays fast by importing nothing heavy: checked by what it imports.

    (Its time is a benchmark's business: a timed assertion here failed on a loaded machine,
    0.55 s against 0.5 s.)
    """
    probe = textwrap.dedent("""
        import json, sys
        before = set(sys.modules)
        from solartrack_cli import cli
        try:
            cli.main(['--help'])
        except SystemExit:
            pass
        new = {m.split('.')[0] for m in set(sys.modules) - before}
        print(json.dumps(sorted(new - set(sys.stdlib_module_names))))
        """)
    result = subprocess.run([sys.executable, '-c', probe], capture_output=True, text=True,
                            timeout=60, cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout.strip().splitlines()[-1]) == ['solartrack_cli']


def test_console_script_in_the_venv_runs(venv_python):
    script = os.path.join(os.path.dirname(venv_python), 'solartrack')
    result = subprocess.run([script, '--help'], capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('usage: solartrack')
    assert ' sun ' in result.stdout
