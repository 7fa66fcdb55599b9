"""
Set up the solartrack workspace in a venv, idempotently: ``make setup`` (via scripts/setup.sh).

Steps, each skipped when a stamp file shows that its inputs have not changed since it last
succeeded:

1. prerequisites: Python 3.11 with venv, CMake >= 3.21, C and C++17 compilers, make;
2. venv: create it (never deleted or recreated here);
3. python dependencies: ``pip install -r requirements/requirements.txt -c
   requirements/constraints.txt`` (exact versions);
4. solartrack_msgs: configure, build and install the interface package into the venv prefix
   with CMake and the ROS 2 wheels' ament/rosidl, as colcon would;
5. python packages: ``pip install --no-deps --use-pep517 -e`` of every ament_python package in
   src/ (PEP 660 editable installs, console scripts in ``<venv>/bin``), so edits to their
   modules take effect without a new set-up;
6. ament index: ``<venv>/lib/<package>/<exe>`` links to the console scripts, so that the
   ``ros2 run`` lookup (``<prefix>/lib/<package>/<exe>`` under AMENT_PREFIX_PATH) finds them,
   and a ``.pth`` file that sets AMENT_PREFIX_PATH to the venv when it is unset;
7. check: the messages import in the venv with nothing else set, ``solartrack --version`` runs;
8. kernels: ``python -m solartrack_engine.warm`` compiles every numba kernel into numba's
   on-disk cache (about a minute the first time), so neither a node nor a run compiles at
   start; redone when a Python source in src/ changed.

A failure stops the set-up with ``setup: FAILED in step '<step>': <reason>`` on stderr and exit
status 1. Stamps and the CMake build tree live in ``<venv>/.solartrack/``; a file lock there
serialises concurrent runs on the same venv.
"""

import argparse
import fcntl
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
SRC = os.path.join(ROOT, 'src')
REQUIREMENTS = os.path.join(ROOT, 'requirements', 'requirements.txt')
CONSTRAINTS = os.path.join(ROOT, 'requirements', 'constraints.txt')
MSGS_PACKAGE = 'solartrack_msgs'
MSGS_TYPES = ('ControllerState', 'Energy', 'SunReference', 'TrackingMetrics')
PYTHON_VERSION = (3, 11)
CMAKE_MIN_VERSION = (3, 21)
# Directories installed verbatim into share/<package>/ by the packages' setup.py.
DATA_DIRECTORIES = ('config', 'data', 'launch')
AMENT_PTH = 'solartrack_ament_prefix.pth'
AMENT_PTH_LINE = ("import os, sys; os.environ.get('AMENT_PREFIX_PATH') or "
                  "os.environ.__setitem__('AMENT_PREFIX_PATH', sys.prefix)\n")
# Run in the venv: reads each package's data_files by running its setup.py with setup() replaced,
# and its console scripts from the metadata pip installed. argv: src directory, package names.
INTROSPECT = """
import importlib.metadata, json, os, runpy, sys
import setuptools
captured = {}
setuptools.setup = lambda **kwargs: captured.update(kwargs)
result = {}
for name in sys.argv[2:]:
    directory = os.path.join(sys.argv[1], name)
    captured.clear()
    os.chdir(directory)
    runpy.run_path(os.path.join(directory, 'setup.py'), run_name='__main__')
    scripts = sorted(entry.name for entry in importlib.metadata.distribution(name).entry_points
                     if entry.group == 'console_scripts')
    result[name] = {'console_scripts': scripts,
                    'data_files': [list(pair) for pair in captured.get('data_files', [])]}
print(json.dumps(result))
"""
# A sourced ROS 2 install (or another venv) must not leak into the build.
FOREIGN_ENVIRONMENT = ('PYTHONPATH', 'PYTHONHOME', 'LD_LIBRARY_PATH', 'AMENT_PREFIX_PATH',
                       'CMAKE_PREFIX_PATH', 'COLCON_PREFIX_PATH', 'VIRTUAL_ENV',
                       '_ROS_WHEELS_BOOTSTRAP_COMPLETE')


class SetupError(Exception):
    """A set-up step failed; the message says why."""


class Setup:
    """
    Run the set-up steps against one venv.

    Parameters
    ----------
    venv : str
        The venv directory.
    python : str
        Interpreter used to create the venv when it does not exist.
    force : bool
        Redo every step regardless of the stamps.
    check_only : bool
        Report which steps are out of date and change nothing.
    jobs : int
        Parallel jobs for the CMake build.
    verbose : bool
        Show the output of pip and CMake even when they succeed.

    """

    def __init__(self, venv, python, force=False, check_only=False, jobs=2, verbose=False):
        self.venv = os.path.abspath(venv)
        self.python = python
        self.force = force
        self.check_only = check_only
        self.jobs = jobs
        self.verbose = verbose
        self.state = os.path.join(self.venv, '.solartrack')
        self.venv_python = os.path.join(self.venv, 'bin', 'python')
        self.step = 'start'
        self.out_of_date = []

    # -- helpers ---------------------------------------------------------------------------

    def log(self, message):
        """Print a progress line."""
        print(f'setup [{self.step}] {message}', flush=True)

    def clean_env(self, **extra):
        """Return os.environ without a foreign ROS or Python environment, plus ``extra``."""
        env = {key: value for key, value in os.environ.items()
               if key not in FOREIGN_ENVIRONMENT}
        env['PATH'] = os.path.join(self.venv, 'bin') + os.pathsep + env.get('PATH', '')
        env['PIP_DISABLE_PIP_VERSION_CHECK'] = '1'
        env.update(extra)
        return env

    def run(self, command, env=None, quiet=False, cwd=None):
        """Run a command; raise SetupError naming it when it fails."""
        printable = ' '.join(command)
        self.log(f'$ {printable}')
        quiet = quiet and not self.verbose
        result = subprocess.run(
            command, env=env if env is not None else self.clean_env(), cwd=cwd,
            stdout=subprocess.PIPE if quiet else None, stderr=subprocess.STDOUT if quiet else None,
            text=True, check=False)
        if result.returncode != 0:
            if quiet and result.stdout:
                sys.stderr.write(result.stdout[-6000:])
            raise SetupError(f'command failed with exit status {result.returncode}: {printable}')
        return result

    def stamp_path(self, name):
        """Return the path of a stamp file."""
        return os.path.join(self.state, name + '.sha256')

    def is_current(self, name, digest):
        """Tell whether the stamp ``name`` holds ``digest``; record it as out of date if not."""
        try:
            with open(self.stamp_path(name), encoding='utf-8') as stamp:
                current = stamp.read().strip() == digest
        except OSError:
            current = False
        if self.force:
            current = False
        if not current:
            self.out_of_date.append(name)
        return current

    def write_stamp(self, name, digest):
        """Record that the step ``name`` succeeded for ``digest``."""
        os.makedirs(self.state, exist_ok=True)
        with open(self.stamp_path(name), 'w', encoding='utf-8') as stamp:
            stamp.write(digest + '\n')

    # -- steps -----------------------------------------------------------------------------

    def check_prerequisites(self):
        """Check the interpreter, CMake, the compilers and make; fail naming what is missing."""
        self.step = 'prerequisites'
        problems = []
        python = self.venv_python if os.path.exists(self.venv_python) else self.python
        try:
            probe = subprocess.run(
                [python, '-c', 'import sys, venv, ensurepip; print(*sys.version_info[:2])'],
                env=self.clean_env(), capture_output=True, text=True, check=False)
            version = tuple(int(part) for part in probe.stdout.split()) if (
                probe.returncode == 0) else None
        except OSError:
            version = None
        if version is None:
            problems.append(f'Python {python} does not run or lacks the venv/ensurepip modules '
                            '(on Debian/Ubuntu: apt install python3.11-venv)')
        elif version != PYTHON_VERSION:
            problems.append(f'{python} is Python {version[0]}.{version[1]}; the ROS 2 Jazzy '
                            'wheels need CPython 3.11')

        cmake = shutil.which('cmake')
        if cmake is None:
            problems.append('cmake not found on PATH (needed to build solartrack_msgs; '
                            f'version >= {CMAKE_MIN_VERSION[0]}.{CMAKE_MIN_VERSION[1]})')
        else:
            probe = subprocess.run([cmake, '--version'], capture_output=True, text=True,
                                   check=False)
            match = re.search(r'version (\d+)\.(\d+)', probe.stdout)
            if not match or tuple(int(g) for g in match.groups()) < CMAKE_MIN_VERSION:
                problems.append(f'cmake >= {CMAKE_MIN_VERSION[0]}.{CMAKE_MIN_VERSION[1]} '
                                f'needed, found: {probe.stdout.splitlines()[:1]}')
        if shutil.which('make') is None:
            problems.append('make not found on PATH (CMake builds with Unix Makefiles)')
        compilers = (
            ('C', os.environ.get('CC', 'cc'), 'c', 'int main(void) { return 0; }\n', []),
            ('C++17', os.environ.get('CXX', 'c++'), 'c++',
             '#include <optional>\nint main() { std::optional<int> x; return x ? 1 : 0; }\n',
             ['-std=c++17']),
        )
        for label, compiler, language, program, flags in compilers:
            problem = self.probe_compiler(compiler, language, program, flags)
            if problem:
                problems.append(f'{label} compiler: {problem}')
        if problems:
            raise SetupError('missing prerequisites:\n  - ' + '\n  - '.join(problems))
        self.log(f'Python {PYTHON_VERSION[0]}.{PYTHON_VERSION[1]}, cmake, make, C and C++ '
                 'compilers: ok')

    @staticmethod
    def probe_compiler(compiler, language, program, flags):
        """Compile a tiny program; return a description of the failure or None."""
        executable = shutil.which(compiler.split()[0]) if compiler else None
        if executable is None:
            return f'{compiler!r} not found on PATH (set CC/CXX or install gcc/g++)'
        with tempfile.TemporaryDirectory(prefix='solartrack-cc-') as tmp:
            result = subprocess.run(
                compiler.split() + flags + ['-x', language, '-', '-o', os.path.join(tmp, 'a')],
                input=program, capture_output=True, text=True, check=False)
        if result.returncode != 0:
            return f'{compiler} cannot compile a test program: {result.stderr.strip()[:300]}'
        return None

    def ensure_venv(self):
        """Create the venv if it does not exist; check its interpreter if it does."""
        self.step = 'venv'
        if os.path.exists(self.venv_python):
            self.log(f'{self.venv} exists')
            return
        if os.path.exists(self.venv) and os.listdir(self.venv):
            raise SetupError(f'{self.venv} exists but has no bin/python; it is not a venv. '
                             'Move it away (this script never deletes it).')
        self.out_of_date.append('venv')
        if self.check_only:
            return
        self.run([self.python, '-m', 'venv', self.venv], env=self.clean_env())

    def install_dependencies(self):
        """Install the pinned dependencies when the requirement files changed."""
        self.step = 'python dependencies'
        digest = hash_files([REQUIREMENTS, CONSTRAINTS], salt=self.interpreter_id())
        if self.is_current('dependencies', digest):
            self.log('up to date')
            return digest
        if self.check_only:
            self.log('out of date')
            return digest
        self.log('installing the pinned dependencies (the first run downloads about 600 MB)')
        self.run([self.venv_python, '-m', 'pip', 'install', '--no-input', '--require-virtualenv',
                  '-r', REQUIREMENTS, '-c', CONSTRAINTS], quiet=True)
        self.write_stamp('dependencies', digest)
        return digest

    def build_msgs(self, dependencies_digest):
        """Configure, build and install solartrack_msgs into the venv when its sources changed."""
        self.step = MSGS_PACKAGE
        source = os.path.join(SRC, MSGS_PACKAGE)
        digest = hash_tree(source, salt=dependencies_digest)
        installed = os.path.join(self.venv, 'share', MSGS_PACKAGE, 'package.xml')
        if self.is_current('msgs', digest) and os.path.exists(installed):
            self.log('up to date')
            return
        if self.check_only:
            self.log('out of date')
            return
        build = os.path.join(self.state, 'build', MSGS_PACKAGE)
        manifest = os.path.join(build, 'install_manifest.txt')
        previous = read_lines(manifest)
        env = self.clean_env(AMENT_PREFIX_PATH=self.venv, CMAKE_PREFIX_PATH=self.venv)
        self.run(['cmake', '-S', source, '-B', build,
                  f'-DCMAKE_INSTALL_PREFIX={self.venv}',
                  f'-DCMAKE_PREFIX_PATH={self.venv}',
                  f'-DPython3_EXECUTABLE={self.venv_python}',
                  '-DCMAKE_BUILD_TYPE=Release', '-DBUILD_TESTING=OFF'], env=env, quiet=True)
        self.run(['cmake', '--build', build, '--parallel', str(self.jobs)], env=env, quiet=True)
        self.run(['cmake', '--install', build], env=env, quiet=True)
        # Files a previous version installed and this one no longer does (a removed message).
        stale = sorted(set(previous) - set(read_lines(manifest)))
        for path in stale:
            if path.startswith(self.venv + os.sep) and os.path.isfile(path):
                os.remove(path)
        if stale:
            self.log(f'removed {len(stale)} stale installed files')
        self.write_stamp('msgs', digest)

    def python_packages(self):
        """Return the ament_python packages in src/, sorted by name."""
        packages = []
        for name in sorted(os.listdir(SRC)):
            directory = os.path.join(SRC, name)
            manifest = os.path.join(directory, 'package.xml')
            if os.path.isfile(os.path.join(directory, 'setup.py')) and os.path.isfile(manifest):
                with open(manifest, encoding='utf-8') as xml:
                    if '<build_type>ament_python</build_type>' in xml.read():
                        packages.append(name)
        return packages

    def install_packages(self, dependencies_digest):
        """Install the ament_python packages in development mode when their metadata changed."""
        self.step = 'python packages'
        changed = []
        digests = {}
        for name in self.python_packages():
            digests[name] = package_digest(os.path.join(SRC, name), dependencies_digest)
            marker = os.path.join(self.venv, 'share', 'ament_index', 'resource_index',
                                  'packages', name)
            if not self.is_current(f'package-{name}', digests[name]) or not os.path.exists(
                    marker):
                changed.append(name)
        if not changed:
            self.log(f'up to date ({", ".join(digests)})')
            return digests
        if self.check_only:
            self.log(f'out of date: {", ".join(changed)}')
            return digests
        command = [self.venv_python, '-m', 'pip', 'install', '--no-input', '--require-virtualenv',
                   '--no-deps', '--no-build-isolation', '--use-pep517']
        for name in changed:
            command += ['-e', os.path.join(SRC, name)]
        self.run(command, quiet=True)
        self.link_executables(changed)
        for name in changed:
            self.write_stamp(f'package-{name}', digests[name])
        return digests

    def link_executables(self, packages):
        """
        Make the packages visible to the ament index as colcon would install them.

        A PEP 660 editable install puts console scripts in ``<venv>/bin`` and installs no
        ``data_files``. This links ``<venv>/lib/<package>/<exe>`` to each console script (where
        ``ros2 run`` looks) and every data file the package's setup.py declares (the ament index
        marker, package.xml, config/ ...) into ``<venv>/share/...``. The data files are symbolic
        links, like ``colcon build --symlink-install``, so edits to them take effect at once.

        Parameters
        ----------
        packages : list of str
            Names of the packages (directories under src/).

        """
        self.step = 'ament index'
        result = subprocess.run([self.venv_python, '-c', INTROSPECT, SRC, *packages],
                                env=self.clean_env(), capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise SetupError(f'cannot read the package metadata: {result.stderr.strip()}')
        for package, info in json.loads(result.stdout).items():
            self.link_package(package, info['console_scripts'], info['data_files'])

    def link_package(self, package, executables, data_files):
        """Create the links of one package and remove the stale ones."""
        directory = os.path.join(self.venv, 'lib', package)
        os.makedirs(directory, exist_ok=True)
        for entry in os.listdir(directory):
            path = os.path.join(directory, entry)
            if entry not in executables and (os.path.islink(path) or os.path.isfile(path)):
                os.remove(path)  # a removed node, or a script of a former `setup.py develop`
        for exe in executables:
            target = os.path.join(self.venv, 'bin', exe)
            if not os.path.exists(target):
                raise SetupError(f'pip did not create the console script {target}')
            replace_link(target, os.path.join(directory, exe))
        source_root = os.path.join(SRC, package)
        wanted = set()
        for destination, sources in data_files:
            for source in sources:
                link = os.path.join(self.venv, destination, os.path.basename(source))
                wanted.add(link)
                replace_link(os.path.join(source_root, source), link)
        share = os.path.join(self.venv, 'share', package)
        for path in tree_files(share, skip=()):
            if (path not in wanted and os.path.islink(path)
                    and os.readlink(path).startswith(source_root + os.sep)):
                os.remove(path)
        shown = ', '.join(executables) or '(none)'
        self.log(f'{package}: lib/{package}/ {shown}; {len(wanted)} data files in share/')

    def ament_prefix_pth(self):
        """Install the .pth file that defaults AMENT_PREFIX_PATH to the venv."""
        self.step = 'ament index'
        site = os.path.join(self.venv, 'lib', f'python{PYTHON_VERSION[0]}.{PYTHON_VERSION[1]}',
                            'site-packages')
        path = os.path.join(site, AMENT_PTH)
        if read_text(path) == AMENT_PTH_LINE:
            return
        self.out_of_date.append('ament-prefix-pth')
        if self.check_only:
            return
        with open(path, 'w', encoding='utf-8') as pth:
            pth.write(AMENT_PTH_LINE)
        self.log(f'wrote {path}')

    def check(self):
        """Import the messages with nothing else set and run ``solartrack --version``."""
        self.step = 'check'
        if self.check_only:
            return
        bare = {'PATH': '/usr/bin:/bin', 'HOME': os.environ.get('HOME', '/tmp')}
        names = ', '.join(MSGS_TYPES)
        probe = subprocess.run(
            [self.venv_python, '-c', f'from {MSGS_PACKAGE}.msg import {names}'],
            env=bare, capture_output=True, text=True, check=False)
        if probe.returncode != 0:
            raise SetupError(f'{MSGS_PACKAGE}.msg does not import in the venv: '
                             f'{probe.stderr.strip()[-2000:]}')
        version = subprocess.run([os.path.join(self.venv, 'bin', 'solartrack'), '--version'],
                                 env=bare, capture_output=True, text=True, check=False)
        if version.returncode != 0:
            raise SetupError(f'solartrack --version failed: {version.stderr.strip()[-2000:]}')
        self.log(f'{MSGS_PACKAGE}.msg imports; {version.stdout.strip()}')

    def warm_kernels(self):
        """Compile the numba kernels into their caches when a source changed."""
        self.step = 'kernels'
        sources = sorted(
            os.path.join(root, name) for root, _, names in os.walk(SRC) for name in names
            if name.endswith('.py'))
        digest = hash_files(sources, salt=self.interpreter_id())
        if self.is_current('kernels', digest):
            self.log('up to date')
            return
        if self.check_only:
            self.log('out of date')
            return
        # numba checks a cached kernel against its own file's time stamp only: a kernel whose
        # callee (another module) changed keeps loading the stale machine code, with the old
        # parameter layout. A change anywhere under src therefore drops every cache.
        stale = 0
        for root, _, names in os.walk(SRC):
            for name in names:
                if name.endswith(('.nbi', '.nbc')):
                    os.remove(os.path.join(root, name))
                    stale += 1
        if stale:
            self.log(f'dropped {stale} stale numba cache files')
        result = subprocess.run([self.venv_python, '-m', 'solartrack_engine.warm'],
                                capture_output=True, text=True, check=False)
        if result.returncode != 0:
            raise SetupError(f'warming the kernels failed: {result.stderr.strip()[-2000:]}')
        self.log(result.stdout.strip())
        self.write_stamp('kernels', digest)

    def interpreter_id(self):
        """Identify the venv's interpreter, so a different one invalidates the stamps."""
        return os.path.realpath(self.venv_python) + ':' + read_text(
            os.path.join(self.venv, 'pyvenv.cfg'))

    def run_all(self):
        """Run every step in order."""
        self.check_prerequisites()
        self.ensure_venv()
        if self.check_only and 'venv' in self.out_of_date:
            return
        os.makedirs(self.state, exist_ok=True)
        with open(os.path.join(self.state, 'setup.lock'), 'w') as lock:
            fcntl.flock(lock, fcntl.LOCK_EX)
            dependencies = self.install_dependencies()
            self.build_msgs(dependencies)
            self.install_packages(dependencies)
            self.ament_prefix_pth()
            self.check()
            self.warm_kernels()


def replace_link(target, link):
    """Make ``link`` a symbolic link to ``target``, replacing what is there."""
    if os.path.islink(link) and os.readlink(link) == target:
        return
    os.makedirs(os.path.dirname(link), exist_ok=True)
    if os.path.lexists(link):
        os.remove(link)
    os.symlink(target, link)


def read_text(path):
    """Return a file's text, or '' when it cannot be read."""
    try:
        with open(path, encoding='utf-8') as handle:
            return handle.read()
    except OSError:
        return ''


def read_lines(path):
    """Return the non-empty lines of a file, or [] when it cannot be read."""
    return [line.strip() for line in read_text(path).splitlines() if line.strip()]


def hash_files(paths, salt=''):
    """Hash the names and contents of files (a missing file hashes as missing)."""
    digest = hashlib.sha256(salt.encode())
    for path in paths:
        digest.update(os.path.relpath(path, ROOT).encode() + b'\0')
        try:
            with open(path, 'rb') as handle:
                digest.update(handle.read())
        except OSError:
            digest.update(b'<missing>')
        digest.update(b'\0')
    return digest.hexdigest()


def tree_files(directory, skip=('__pycache__',)):
    """List the files under a directory, sorted, skipping hidden and cache directories."""
    found = []
    for root, dirnames, filenames in os.walk(directory):
        dirnames[:] = sorted(d for d in dirnames if not d.startswith('.') and d not in skip)
        found += [os.path.join(root, f) for f in sorted(filenames) if not f.startswith('.')]
    return found


def hash_tree(directory, salt=''):
    """Hash every file under a directory."""
    return hash_files(tree_files(directory), salt)


def package_digest(directory, salt):
    """
    Hash what an editable install of an ament_python package depends on.

    The module sources and data files are not hashed (the editable install reads the modules in
    place, the data files are linked); what is hashed is what pip and the links depend on:
    setup.py, setup.cfg and package.xml, the names of the resource and data files, the set of
    (sub)packages and which node modules define ``main()`` (the console scripts).

    Parameters
    ----------
    directory : str
        The package's directory (with setup.py).
    salt : str
        Mixed into the hash (the dependencies' digest).

    Returns
    -------
    str
        Hex digest.

    """
    name = os.path.basename(directory)
    files = [os.path.join(directory, f) for f in ('setup.py', 'setup.cfg', 'package.xml')]
    # Data files are linked, so only their names matter.
    layout = [os.path.relpath(path, directory) for path in tree_files(
        os.path.join(directory, 'resource'))]
    for data in DATA_DIRECTORIES:
        layout += [os.path.relpath(path, directory)
                   for path in tree_files(os.path.join(directory, data))]
    for path in tree_files(os.path.join(directory, name)):
        relative = os.path.relpath(path, directory)
        if os.path.basename(path) == '__init__.py':
            layout.append(relative)
        elif os.path.basename(os.path.dirname(path)) == 'nodes' and path.endswith('.py'):
            has_main = re.search(r'^def main\(', read_text(path), re.MULTILINE) is not None
            layout.append(f'{relative}:{has_main}')
    return hash_files(files, salt=salt + '\n' + '\n'.join(layout))


def main(argv=None):
    """
    Run the set-up.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments.

    Returns
    -------
    int
        0 on success (with ``--check``: 0 when everything is up to date), 1 otherwise.

    """
    parser = argparse.ArgumentParser(prog='scripts/setup.sh', description=__doc__.splitlines()[1])
    parser.add_argument('--venv', default=os.environ.get('SOLARTRACK_VENV',
                                                         os.path.join(ROOT, '.venv')),
                        help='venv directory (default: $SOLARTRACK_VENV or .venv)')
    parser.add_argument('--python', default=sys.executable,
                        help='Python 3.11 used to create the venv (default: this interpreter)')
    parser.add_argument('--force', action='store_true', help='redo every step')
    parser.add_argument('--check', action='store_true',
                        help='only report whether the set-up is up to date (exit 1 if not)')
    parser.add_argument('--jobs', type=int, default=os.cpu_count() or 2,
                        help='parallel build jobs')
    parser.add_argument('--verbose', action='store_true',
                        help='show the output of pip and CMake')
    args = parser.parse_args(argv)
    setup = Setup(args.venv, args.python, force=args.force, check_only=args.check,
                  jobs=args.jobs, verbose=args.verbose)
    start = time.monotonic()
    try:
        setup.run_all()
    except SetupError as exc:
        print(f"setup: FAILED in step '{setup.step}': {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"setup: interrupted in step '{setup.step}'", file=sys.stderr)
        return 130
    elapsed = time.monotonic() - start
    if args.check:
        if setup.out_of_date:
            print(f'setup: out of date: {", ".join(setup.out_of_date)}')
            return 1
        print(f'setup: up to date ({elapsed:.1f} s)')
        return 0
    done = ', '.join(setup.out_of_date) or 'nothing to do'
    print(f'setup: done in {elapsed:.1f} s ({done}); venv: {setup.venv}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
