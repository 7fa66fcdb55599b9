"""
Load runs from bags for the comparison report: label, case, time axis and the topics read.

A run is one bag. Its label is the controller named in the bag's run metadata
(``solartrack.run``, written by the offline engine), its case the metadata's ``scenario.case``;
a bag without that metadata (a ``ros2 bag record`` of the hardware) is labelled with its
directory name and filed under the case ``'other'``. Only the topics a figure or the metrics
table needs are read, and each only if the bag has messages on it.
"""

import dataclasses
from pathlib import Path
import warnings

import numpy as np
from solartrack_bag import topics

#: Topics the report may read, in the order they are asked for.
REPORT_TOPICS = (topics.GROUND_TRUTH, topics.SUN_REFERENCE, topics.CONTROLLER_STATE,
                 topics.EFFORT_COMMANDS, topics.ENERGY, topics.METRICS, topics.METRICS_SETTLED,
                 topics.JOINT_STATES, topics.SUPERVISOR_MODE)

#: Joint names of JointState messages, in axis order (0 = azimuth, 1 = elevation).
JOINT_NAMES = ('azimuth_joint', 'elevation_joint')

#: Cases of the paper's Section 4.2, drawn as its Figs. 3-9 and 16-17.
PAPER_CASES = ('undisturbed', 'disturbed')
OTHER_CASE = 'other'

#: Preferred order of controllers in tables and legends.
CONTROLLER_ORDER = ('aadrc', 'aadrc:service', 'assc', 'ladrc', 'pid')

#: Names the paper gives the controllers.
CONTROLLER_NAMES = {'aadrc': 'AADRC', 'aadrc:service': 'AADRC service', 'assc': 'ASSC',
                    'ladrc': 'LADRC', 'pid': 'PID'}

NS_PER_H = 3_600_000_000_000


class BagUnreadable(Exception):
    """A path could not be read as a bag; the message is one line and names it."""


@dataclasses.dataclass
class Run:
    """
    One bag loaded for the report.

    Attributes
    ----------
    path : pathlib.Path
        The bag as given on the command line.
    name : str
        The bag's directory (or file) name.
    label : str
        The controller of the run metadata, else ``name``.
    controller : str or None
        Controller of the run metadata (``'aadrc'``, ...), None without metadata.
    case : str
        ``scenario.case`` of the run metadata, else ``'other'``.
    metadata : dict
        The run metadata (empty for bags of other writers).
    start_h : float or None
        The paper's time t (local solar time) at ``t0_ns``, None when the metadata does not
        give ``scenario.start_h``. [h]
    t0_ns : int
        Time origin of the time axis: tick 0 of the engine's run, else the bag's first
        message. [ns]
    topics : dict
        Topic -> :class:`solartrack_bag.TopicData`, only the topics read.
    counts : dict
        Topic -> message count of every topic in the bag.
    warnings : list of tuple
        ``(kind, line)`` of each warning raised while reading: kind ``'truncated'`` (read up
        to the last complete chunk), ``'data'`` (a chunk or topic skipped) or ``'other'``.
    truncated : bool
        Whether the bag ended early (a killed run) and was read up to its last complete chunk.
    data_lost : bool
        Whether part of the bag could not be read and was skipped.
    suffix : str
        Appended to the legend name when several runs of a case share a label.

    """

    path: Path
    name: str
    label: str
    controller: object
    case: str
    metadata: dict
    start_h: object
    t0_ns: int
    topics: dict
    counts: dict
    warnings: list = dataclasses.field(default_factory=list)
    truncated: bool = False
    data_lost: bool = False
    suffix: str = ''

    @property
    def display(self):
        """Return the legend name: the paper's name of the controller, else the label."""
        name = CONTROLLER_NAMES.get(self.label, self.label)
        return f'{name} ({self.suffix})' if self.suffix else name

    @property
    def source(self):
        """Return the kind of bag, from its run metadata (shown in the report's runs table)."""
        m = self.metadata
        replay = m.get('replay')
        if isinstance(replay, dict):
            return (f'replay: {replay.get("controller")} open loop on the recorded measurements '
                    '(figures and metrics of the recording; the new commands are on '
                    '/solartrack/replay/effort_controller/commands)')
        graph = m.get('graph')
        if isinstance(graph, dict):
            return f'live graph ({graph.get("mode", "?")} mode, solartrack up)'
        if isinstance(m.get('scenario'), dict):
            return 'offline engine (solartrack simulate)'
        return 'recording without run metadata (e.g. ros2 bag record)'

    @property
    def solar_time(self):
        """Tell whether the time axis is the paper's local solar time."""
        return self.start_h is not None

    def has(self, topic):
        """
        Tell whether a topic was read and has messages.

        Parameters
        ----------
        topic : str
            Topic name.

        Returns
        -------
        bool
            True when the topic is in :attr:`topics` with at least one message.

        """
        data = self.topics.get(topic)
        return data is not None and len(data) > 0

    def hours(self, t_ns):
        """
        Convert log times to the report's time axis.

        Parameters
        ----------
        t_ns : numpy.ndarray
            Log times. [ns]

        Returns
        -------
        numpy.ndarray
            Local solar time when :attr:`start_h` is known, else hours since the bag's
            start. [h]

        """
        offset_h = (np.asarray(t_ns, dtype=np.int64) - self.t0_ns) / NS_PER_H
        return offset_h + (self.start_h if self.start_h is not None else 0.0)

    def sort_key(self):
        """Return a key that orders runs by controller (the paper's order), then label."""
        if self.label in CONTROLLER_ORDER:
            return (CONTROLLER_ORDER.index(self.label), self.label)
        return (len(CONTROLLER_ORDER), self.label)


def _finite_number(value):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    value = float(value)
    return value if np.isfinite(value) else None


def describe_metadata(name, metadata):
    """
    Derive label, controller, case and solar-time origin from a bag's run metadata.

    Parameters
    ----------
    name : str
        The bag's directory name (the label when the metadata names no controller).
    metadata : dict
        The run metadata (``solartrack_bag.read_run_metadata``).

    Returns
    -------
    tuple
        ``(label, controller, case, start_h, t0_ns)``; ``controller``, ``start_h`` and
        ``t0_ns`` may be None.

    """
    scenario = metadata.get('scenario')
    scenario = scenario if isinstance(scenario, dict) else {}
    controller = metadata.get('controller', scenario.get('controller'))
    controller = controller if isinstance(controller, str) and controller else None
    case = scenario.get('case')
    case = case if isinstance(case, str) and case else None
    if controller is None:
        return name, None, OTHER_CASE, None, None
    start_h = _finite_number(scenario.get('start_h'))
    t0 = metadata.get('reference_t0_ns')
    t0_ns = int(t0) if isinstance(t0, int) and not isinstance(t0, bool) else None
    return controller, controller, case or OTHER_CASE, start_h, t0_ns


def _one_line(text):
    return ' '.join(str(text).split())


def _reorder_joints(data):
    """Put JointState columns in axis order when the names say they are swapped."""
    names = data.fields.get('name')
    if names is None or names.ndim != 2 or names.shape[1] != 2 or len(names) == 0:
        return data
    if tuple(names[0]) != JOINT_NAMES[::-1]:
        return data
    fields = dict(data.fields)
    for key in ('position', 'velocity', 'effort'):
        array = fields.get(key)
        if array is not None and array.ndim == 2 and array.shape[1] == 2:
            fields[key] = array[:, ::-1]
    return dataclasses.replace(data, fields=fields)


def wanted_topics(counts):
    """
    Choose the topics to read from a bag, given its message counts.

    ``/joint_states`` is read only when neither the ground truth nor the controller state is
    there (the tracking error then comes from the measured joint angles).

    Parameters
    ----------
    counts : dict
        Topic -> message count.

    Returns
    -------
    list of str
        Topics to read (each with messages).

    """
    present = {topic for topic, count in counts.items() if count > 0}
    wanted = [topic for topic in REPORT_TOPICS
              if topic in present and topic != topics.JOINT_STATES]
    if topics.JOINT_STATES in present and topics.CONTROLLER_STATE not in present and \
            not {topics.GROUND_TRUTH, topics.SUN_REFERENCE} <= present:
        wanted.append(topics.JOINT_STATES)
    return wanted


def load_run(path):
    """
    Read one bag's run metadata and the topics the report needs.

    Parameters
    ----------
    path : path-like
        Bag directory (with or without ``metadata.yaml``) or ``.mcap`` file.

    Returns
    -------
    Run
        The loaded run.

    Raises
    ------
    BagUnreadable
        If the path is not a bag or cannot be read (one-line message naming it).

    """
    import solartrack_bag as sb

    path = Path(path)
    name = path.name if path.is_dir() or path.suffix != '.mcap' else path.stem
    name = name or str(path)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter('always')
        try:
            info = sb.bag_info(path)
            counts = {topic: int(item.message_count) for topic, item in info.topics.items()}
            data = sb.read_bag(path, topics=wanted_topics(counts))
        except sb.BagError as exc:
            message = _one_line(exc)
            if str(path) not in message:
                message = f'{path}: {message}'
            raise BagUnreadable(message) from None
        except (OSError, MemoryError) as exc:
            raise BagUnreadable(f'{path}: cannot read: {type(exc).__name__}: '
                                f'{_one_line(exc)}') from None
    run_warnings = {}
    for item in caught:
        if issubclass(item.category, sb.BagTruncatedWarning):
            kind = 'truncated'
        elif issubclass(item.category, sb.BagDataWarning):
            kind = 'data'
        else:
            kind = 'other'
        # bag_info and read_bag each warn about a truncated file: keep read_bag's, the last.
        key = kind if kind == 'truncated' else (kind, str(item.message))
        run_warnings[key] = (kind, _one_line(item.message))
    truncated = any(kind == 'truncated' for kind, _ in run_warnings.values())
    data_lost = any(kind == 'data' for kind, _ in run_warnings.values())
    truncated |= bool(info.truncated)
    for topic in (topics.GROUND_TRUTH, topics.JOINT_STATES):
        if topic in data:
            data[topic] = _reorder_joints(data[topic])
    metadata = info.run_metadata if isinstance(info.run_metadata, dict) else {}
    label, controller, case, start_h, t0_ns = describe_metadata(name, metadata)
    if t0_ns is None:
        t0_ns = int(info.start_ns) if info.start_ns is not None else 0
    return Run(path=path, name=name, label=label, controller=controller, case=case,
               metadata=metadata, start_h=start_h, t0_ns=t0_ns, topics=data, counts=counts,
               warnings=list(run_warnings.values()), truncated=truncated, data_lost=data_lost)


def disambiguate(runs):
    """
    Make legend names unique: runs sharing a label and a case get their bag name appended.

    Parameters
    ----------
    runs : list of Run
        The runs, changed in place.

    """
    seen = {}
    for run in runs:
        seen.setdefault((run.label, run.case), []).append(run)
    for group in seen.values():
        if len(group) > 1:
            for run in group:
                run.suffix = run.name if run.label != run.name else str(run.path)


def group_cases(runs):
    """
    Group runs by case: the paper's two cases first, then the others alphabetically.

    Parameters
    ----------
    runs : list of Run
        The runs.

    Returns
    -------
    dict
        Case -> runs of that case in :meth:`Run.sort_key` order (only cases with runs).

    """
    cases = {}
    for run in sorted(runs, key=Run.sort_key):
        cases.setdefault(run.case, []).append(run)
    others = sorted(c for c in cases if c not in PAPER_CASES)
    order = [c for c in PAPER_CASES if c in cases] + others
    return {case: cases[case] for case in order}
