"""balbot's wire contract for Python plants and hardware adapters.

The same bytes, names and rules as the Rust crate ``balbot-wire``
(``interfaces/wire/src``; layout in ``docs/wire.md``, behaviour in ``docs/adapters.md``),
on iceoryx2 0.10's Python bindings (``pip install iceoryx2==0.10.0``).
Import it with ``PYTHONPATH=python``.

What it gives a plant:

- ``StateSample`` and ``TorqueCommand``: ctypes structures with the wire
  layout and the versioned iceoryx2 type names (a ``type_name()`` static
  method: without it iceoryx2 would name the type after the Python class,
  and the controller would refuse it as another wire version);
- the flags (``StateFlags``, ``DriveStatus``, ``TorqueFlags``), service
  names and quality of service (``ServiceNames``, ``open_services``);
- for a commander, ``MotionCommand`` (``balbot::MotionCommand::v1``), its
  modes (``MotionMode``) and ``open_command_service`` (the rules a command
  must keep are in ``docs/wire.md``, "Motion commands");
- ``PlantPorts``: the plant's node, services and ports, set up in the order
  the protocol needs, refusing to be a second plant on one robot;
- ``monotonic_ns``, ``sleep_until_ns`` and ``wait_for_answer``: a deadline
  wait that does not rely on iceoryx2's ``Listener.timed_wait`` (whose
  timeout the kernel keeps in jiffies: a 1 us - 2 ms wait nobody answers
  returns after ~8 ms at HZ 250);
- ``judge`` and ``Watchdog``: the command checks and the safe-mode rule;
- ``StopFlag``: SIGINT/SIGTERM end the loop after its tick.
"""

import ctypes
import enum
import os
import signal
import stat
import time

import iceoryx2 as iox2

WIRE_VERSION = 3
STATE_TYPE_NAME = "balbot::StateSample::v3"
TORQUE_TYPE_NAME = "balbot::TorqueCommand::v3"
#: Versioned apart from the plant's wire (a commander is not an adapter).
COMMAND_TYPE_NAME = "balbot::MotionCommand::v1"
#: StateSample.applied_seq before any command, and in safe mode.
NO_COMMAND = (1 << 64) - 1
#: A time stamp this far past the receiver's clock is from the future [ns].
FUTURE_TOLERANCE_NS = 1_000_000

#: The attribute every balbot sample service carries (interfaces/wire/src/services.rs):
#: a service without it was created by another program and is refused.
WIRE_ATTRIBUTE_KEY = "balbot.wire"
WIRE_ATTRIBUTE_VALUE = "1"
#: Quality of service of both sample services (a peer must ask for the same
#: or less; iceoryx2 refuses larger than the stored settings).
MAX_PUBLISHERS = 1
MAX_SUBSCRIBERS = 8
HISTORY_SIZE = 1
SUBSCRIBER_BUFFER = 128
MAX_NODES = 16
#: History and subscriber buffer of the command service (the other QoS as
#: above): a controller that starts late still gets a script's look-ahead.
COMMAND_BUFFER = 64
#: Quality of service of both wake-up events.
MAX_NOTIFIERS = 2
MAX_LISTENERS = 8
#: The instance ``balbot run`` and the binaries use unless told otherwise.
DEFAULT_INSTANCE = "robot0"


class StateFlags(enum.IntFlag):
    """Bits of StateSample.flags."""

    SAFE_MODE = 1 << 0
    SATURATED = 1 << 1
    FALLEN = 1 << 2
    DEADLINE_MISSED = 1 << 3
    LOCKSTEP = 1 << 4
    FINAL = 1 << 5
    SKIPPED = 1 << 6


class DriveStatus(enum.IntFlag):
    """Bits of StateSample.drive_status."""

    FAULT = 1 << 0
    OVER_CURRENT = 1 << 1
    ENCODER_ERROR = 1 << 2
    OVER_TEMPERATURE = 1 << 3
    UNDER_VOLTAGE = 1 << 4


class TorqueFlags(enum.IntFlag):
    """Bits of TorqueCommand.flags."""

    SINGULAR = 1 << 0
    INPUT_REJECTED = 1 << 1
    OUTPUT_INVALID = 1 << 2
    REINITIALISED = 1 << 3
    STOOD_DOWN = 1 << 4
    #: The outer loops ran: the ``*_ref`` fields hold their reference.
    MOTION = 1 << 5
    ZERO_TORQUE = SINGULAR | INPUT_REJECTED | OUTPUT_INVALID | STOOD_DOWN


class MotionMode(enum.IntEnum):
    """Values of MotionCommand.mode."""

    #: Stop (shaped) and hold the position where the robot stops.
    HOLD = 0
    #: Drive at ``v_m_s`` and turn at ``omega_rad_s``.
    VELOCITY = 1
    #: Go to (``x_m``, ``y_m``) and face ``theta_rad``: turn, drive, turn.
    POSE = 2


#: Bits of MotionCommand.flags defined in v1: none (a command with any set is rejected).
COMMAND_FLAGS_DEFINED = 0


class StateSample(ctypes.Structure):
    """Plant -> controller, once per tick. 136 bytes, alignment 8."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("plant_time_ns", ctypes.c_uint64),
        ("publish_time_ns", ctypes.c_uint64),
        ("q", ctypes.c_double * 6),
        ("eta", ctypes.c_double * 2),
        ("alpha_dot", ctypes.c_double),
        ("period_ns", ctypes.c_uint64),
        ("applied_seq", ctypes.c_uint64),
        ("delivered_tau_nm", ctypes.c_double * 2),
        ("flags", ctypes.c_uint32),
        ("drive_status", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, versioned: what the controller checks."""
        return STATE_TYPE_NAME


class TorqueCommand(ctypes.Structure):
    """Controller -> plant, once per state. 128 bytes, alignment 8. A plant
    needs the fields up to ``flags``; the rest (the outer loops' reference,
    valid with ``TorqueFlags.MOTION``, and the command counters) is for
    recorders, monitors and commanders."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("tau_nm", ctypes.c_double * 2),
        ("receive_time_ns", ctypes.c_uint64),
        ("publish_time_ns", ctypes.c_uint64),
        ("alpha_d_rad", ctypes.c_double),
        ("e_alpha_rad", ctypes.c_double),
        ("e_eta_rad_s", ctypes.c_double * 2),
        ("flags", ctypes.c_uint32),
        ("capped_commands", ctypes.c_uint32),
        ("x_ref_m", ctypes.c_double),
        ("y_ref_m", ctypes.c_double),
        ("theta_ref_rad", ctypes.c_double),
        ("v_ref_m_s", ctypes.c_double),
        ("omega_ref_rad_s", ctypes.c_double),
        ("rejected_commands", ctypes.c_uint32),
        ("reserved", ctypes.c_uint32),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, versioned."""
        return TORQUE_TYPE_NAME


class MotionCommand(ctypes.Structure):
    """Commander -> controller, on ``balbot/<instance>/command``. 72 bytes,
    alignment 8. ``seq`` increases with every command (keep-alives too);
    ``start_plant_time_ns`` 0 means at once; ``mode`` is a ``MotionMode``;
    ``flags`` must be 0. Commands keep the robot moving only while they keep
    coming (the controller's deadman, ``--command-timeout``)."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("publish_time_ns", ctypes.c_uint64),
        ("start_plant_time_ns", ctypes.c_uint64),
        ("mode", ctypes.c_uint32),
        ("flags", ctypes.c_uint32),
        ("v_m_s", ctypes.c_double),
        ("omega_rad_s", ctypes.c_double),
        ("x_m", ctypes.c_double),
        ("y_m", ctypes.c_double),
        ("theta_rad", ctypes.c_double),
    ]

    @staticmethod
    def type_name() -> str:
        """The iceoryx2 type name, versioned on its own."""
        return COMMAND_TYPE_NAME


class ServiceNames:
    """The service names of one robot instance."""

    def __init__(self, instance: str):
        ok = 0 < len(instance) <= 64 and all(c.isascii() and (c.isalnum() or c in "-_") for c in instance)
        if not ok:
            raise ValueError(f"invalid robot instance name `{instance}`: use letters, digits, '-' and '_'")
        base = f"balbot/{instance}"
        self.instance = instance
        self.state = f"{base}/state"
        self.torque = f"{base}/torque"
        self.state_ready = f"{base}/state/ready"
        self.torque_ready = f"{base}/torque/ready"
        self.command = f"{base}/command"


#: Names the iceoryx2 configuration file balbot uses (as ``balbot_wire::iceoryx``).
CONFIG_ENV = "BALBOT_ICEORYX2_CONFIG"
#: The file balbot reads when ``CONFIG_ENV`` is not set.
SYSTEM_CONFIG_FILE = "/etc/balbot/iceoryx2.toml"


class UnsafeRoot(RuntimeError):
    """The iceoryx2 root directory is not this user's alone (see docs/security.md)."""


def config_file():
    """The configuration file by balbot's rule, or ``None`` for iceoryx2's
    defaults: never ``config/iceoryx2.toml`` in the working directory."""
    chosen = os.environ.get(CONFIG_ENV)
    if chosen:
        return chosen
    return SYSTEM_CONFIG_FILE if os.path.exists(SYSTEM_CONFIG_FILE) else None


def _judge_root(root: str):
    """Refuse a root another user owns or may write, or one in a directory
    others may change (the same rule as ``balbot_wire::iceoryx``)."""
    euid = os.geteuid()
    parent = os.path.dirname(root.rstrip("/"))
    while parent:
        if os.path.exists(parent):
            st = os.stat(parent)
            swappable = st.st_mode & 0o022 and not st.st_mode & stat.S_ISVTX
            if st.st_uid not in (euid, 0) or swappable:
                raise UnsafeRoot(f"iceoryx2 root `{root}` lies in a directory others may change: {parent}")
        if parent == "/":
            break
        parent = os.path.dirname(parent)
    if not os.path.lexists(root):
        os.makedirs(root, mode=0o700)
    st = os.lstat(root)
    if not stat.S_ISDIR(st.st_mode):
        raise UnsafeRoot(f"iceoryx2 root `{root}` is not a directory (or is a symbolic link)")
    if st.st_uid != euid:
        raise UnsafeRoot(f"iceoryx2 root `{root}` is owned by uid {st.st_uid}, not by this process's uid {euid}")
    if st.st_mode & 0o022:
        raise UnsafeRoot(f"iceoryx2 root `{root}` may be written by group or others (mode {st.st_mode & 0o7777:o})")


_CONFIG = None


def iceoryx_config():
    """balbot's iceoryx2 configuration, installed as iceoryx2's global one,
    its root checked (once per process)."""
    global _CONFIG
    if _CONFIG is None:
        path = iox2.FilePath.new(config_file() or "/dev/null")
        config = iox2.config.setup_global_config_from_file(path)
        _judge_root(config.global_cfg.root_path.to_string())
        _CONFIG = config
    return _CONFIG


def create_node(role: str, names: ServiceNames):
    """A node named ``balbot-<role>-<instance>`` under balbot's iceoryx2
    configuration. Signal handling stays with the process (its loop checks a
    ``StopFlag``): iceoryx2 installs none."""
    iox2.set_log_level_from_env_or(iox2.LogLevel.Error)
    config = iceoryx_config()
    return (
        iox2.NodeBuilder.new()
        .config(config)
        .name(iox2.NodeName.new(f"balbot-{role}-{names.instance}"))
        .signal_handling_mode(iox2.SignalHandlingMode.Disabled)
        .create(iox2.ServiceType.Ipc)
    )


class ForeignService(RuntimeError):
    """A service that exists, but not as balbot creates it (see docs/security.md)."""


#: The refusal event (``balbot_wire::refusal``): its name and settings never
#: change with the wire version, so a refused peer of any version reaches
#: the controller that created the service.
REFUSED_EVENT_ID_MAX = 0xFFF
REFUSED_MAX_NOTIFIERS = 16
REFUSED_MAX_LISTENERS = 4
REFUSED_MAX_NODES = 24
#: Why a peer was refused (the event id's low two bits).
REFUSED_TYPES, REFUSED_ATTRIBUTES, REFUSED_PUBLISHERS = 0, 1, 2
_REFUSED_SERVICES = {"state": 0, "torque": 1, "command": 2}  # and "stats/…": 3


def refusal_event_id(wire_version: int, service_name: str, reason: int):
    """The refusal's event id, ``version << 4 | service << 2 | reason`` (None:
    not a sample service)."""
    parts = service_name.split("/", 2)
    if len(parts) < 3:
        return None
    tail = parts[2]
    service = 3 if tail.startswith("stats/") else _REFUSED_SERVICES.get(tail)
    if service is None:
        return None
    return min(wire_version, 255) << 4 | service << 2 | reason


def announce_refusal(node, service_name: str, reason: int) -> None:
    """Tell the instance's controller this process was refused by a service
    (best effort: the caller raises the refusal either way)."""
    event_id = refusal_event_id(WIRE_VERSION, service_name, reason)
    if event_id is None:
        return
    root, instance = service_name.split("/", 2)[:2]
    try:
        event = (
            node.service_builder(iox2.ServiceName.new(f"{root}/{instance}/refused"))
            .event()
            .event_id_max_value(REFUSED_EVENT_ID_MAX)
            .max_notifiers(REFUSED_MAX_NOTIFIERS)
            .max_listeners(REFUSED_MAX_LISTENERS)
            .max_nodes(REFUSED_MAX_NODES)
            .disable_notifier_created_event()
            .disable_notifier_dropped_event()
            .disable_notifier_dead_event()
            .open_or_create()
        )
        event.notifier_builder().create().notify_with_custom_event_id(iox2.EventId.new(event_id))
    except Exception:  # noqa: BLE001 - best effort, the refusal itself is raised
        pass


def _sample_service(node, name: str, payload, history: int = HISTORY_SIZE, buffer: int = SUBSCRIBER_BUFFER):
    """Open or create a sample service with balbot's QoS and attribute; refuse
    one someone else created (no attribute) or with a second publisher slot."""
    verifier = iox2.AttributeVerifier.new().require(
        iox2.AttributeKey.new(WIRE_ATTRIBUTE_KEY), iox2.AttributeValue.new(WIRE_ATTRIBUTE_VALUE)
    )
    try:
        service = (
            node.service_builder(iox2.ServiceName.new(name))
            .publish_subscribe(payload)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .history_size(history)
            .subscriber_max_buffer_size(buffer)
            .enable_safe_overflow(True)
            .max_nodes(MAX_NODES)
            .open_or_create_with_attributes(verifier)
        )
    except Exception as e:  # iceoryx2 raises its own error types
        if "IncompatibleTypes" in repr(e):
            announce_refusal(node, name, REFUSED_TYPES)
        if "IncompatibleAttributes" in repr(e):
            announce_refusal(node, name, REFUSED_ATTRIBUTES)
            raise ForeignService(
                f"service `{name}` exists without balbot's attribute {WIRE_ATTRIBUTE_KEY} = {WIRE_ATTRIBUTE_VALUE}: "
                "another process created it"
            ) from e
        raise
    found = service.static_config.max_publishers
    if found != MAX_PUBLISHERS:
        announce_refusal(node, name, REFUSED_PUBLISHERS)
        raise ForeignService(
            f"service `{name}` exists with max_publishers = {found}, not balbot's {MAX_PUBLISHERS}: "
            "another process created it"
        )
    return service


def _event_service(node, name: str):
    return (
        node.service_builder(iox2.ServiceName.new(name))
        .event()
        .max_notifiers(MAX_NOTIFIERS)
        .max_listeners(MAX_LISTENERS)
        .max_nodes(MAX_NODES)
        .open_or_create()
    )


def open_services(node, names: ServiceNames):
    """The instance's four services with balbot's QoS: (state, torque, state_ready, torque_ready)."""
    return (
        _sample_service(node, names.state, StateSample),
        _sample_service(node, names.torque, TorqueCommand),
        _event_service(node, names.state_ready),
        _event_service(node, names.torque_ready),
    )


def open_command_service(node, names: ServiceNames):
    """The command service (``balbot/<instance>/command``) with balbot's QoS:
    one publisher (one commander per instance), history and buffer
    ``COMMAND_BUFFER``."""
    return _sample_service(node, names.command, MotionCommand, COMMAND_BUFFER, COMMAND_BUFFER)


#: Exit status when another process holds the publisher slot: a supervisor
#: retries it (``balbot_wire::exit::Exit::SlotHeld``); other set-up errors exit 2.
SLOT_HELD_EXIT = 6
SETUP_EXIT = 2


class SecondPlant(Exception):
    """A plant already publishes states on the robot instance (exit with ``SLOT_HELD_EXIT``)."""


class PlantPorts:
    """The plant's node, services and ports on one robot instance."""

    def __init__(self, instance: str, role: str = "plant"):
        self.names = ServiceNames(instance)
        self.node = create_node(role, self.names)
        self.state_service, self.torque_service, state_ready, torque_ready = open_services(self.node, self.names)
        try:
            self.state = self.state_service.publisher_builder().create()
        except iox2.PublisherCreateError as e:
            raise SecondPlant(
                f"another plant or hardware adapter already publishes state for robot instance "
                f"`{instance}` (one state publisher per instance); stop it or use another --instance"
            ) from e
        self.torque = self.torque_service.subscriber_builder().create()
        self.state_ready = state_ready.notifier_builder().create()
        self.torque_ready = torque_ready.listener_builder().create()

    def controller_connected(self) -> bool:
        """A controller creates its state subscriber first and its torque
        publisher last: a torque publisher means it listens."""
        return self.torque_service.dynamic_config.number_of_publishers > 0

    def publish(self, sample: StateSample) -> None:
        """Loan, write in place, send, wake the controller."""
        self.state.loan_uninit().write_payload(sample).send()
        self.state_ready.notify()

    def answers(self):
        """Every TorqueCommand waiting, oldest first, as copies."""
        out = []
        while True:
            sample = self.torque.receive()
            if sample is None:
                return out
            out.append(TorqueCommand.from_buffer_copy(sample.payload().contents))


def monotonic_ns() -> int:
    """CLOCK_MONOTONIC [ns], the clock every balbot time stamp is on."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


def sleep_until_ns(deadline_ns: int) -> None:
    """Sleep to an absolute CLOCK_MONOTONIC deadline (returns at once for a past one)."""
    while True:
        remaining = deadline_ns - monotonic_ns()
        if remaining <= 0:
            return
        time.sleep(remaining * 1e-9)


#: How often ``wait_for_answer`` looks for the answer [ns]: its precision.
POLL_SLICE_NS = 50_000


def wait_for_answer(ports: PlantPorts, seq: int, deadline_ns: int, late=None):
    """The TorqueCommand answering ``seq`` and when it was taken, or None at
    the deadline. Polls every ``POLL_SLICE_NS`` instead of trusting
    ``Listener.timed_wait``, so an unanswered wait ends within a slice (and
    the OS timer's lateness) of its deadline, never a jiffy late. Answers to
    older seqs are counted through ``late`` (a callable) and dropped."""
    while True:
        for cmd in ports.answers():
            if cmd.seq == seq:
                return cmd, monotonic_ns()
            if late is not None and cmd.seq < seq:
                late()
        now = monotonic_ns()
        if now >= deadline_ns:
            return None
        ports.torque_ready.try_wait()  # keep the notification socket drained
        time.sleep(min(POLL_SLICE_NS, deadline_ns - now) * 1e-9)


def judge(cmd: TorqueCommand, receive_ns: int, limit_nm: float):
    """What the plant makes of an answer: ("apply", (tau1, tau2), clamped),
    ("non-finite", None, False) or ("from-the-future", None, False)."""
    tau = (cmd.tau_nm[0], cmd.tau_nm[1])
    if not all(t == t and abs(t) != float("inf") for t in tau):
        return "non-finite", None, False
    if cmd.publish_time_ns > receive_ns + FUTURE_TOLERANCE_NS:
        return "from-the-future", None, False
    clamped = tuple(max(-limit_nm, min(limit_nm, t)) for t in tau)
    return "apply", clamped, clamped != tau


class Watchdog:
    """No valid torque for ``timeout_periods`` consecutive ticks: safe mode,
    until ``resume_after`` consecutive valid ones. It arms on the first
    valid command (before it the drives are not yet active: no fault)."""

    def __init__(self, timeout_periods: int = 3, resume_after: int = 3):
        self.timeout_periods = timeout_periods
        self.resume_after = resume_after
        self.safe = False
        self._armed = False
        self._bad = 0
        self._good = 0

    def tick(self, valid: bool) -> bool:
        """One tick's verdict; returns whether the drives are in safe mode now."""
        self._armed |= valid
        if not self._armed:
            return False
        if valid:
            self._bad, self._good = 0, self._good + 1
        else:
            self._bad, self._good = self._bad + 1, 0
        if not self.safe and self._bad >= self.timeout_periods:
            self.safe = True
        elif self.safe and self._good >= self.resume_after:
            self.safe = False
        return self.safe


class StopFlag:
    """Set by SIGINT or SIGTERM: the loop finishes its tick, sends a FINAL
    state and stops. (Python runs the handler between bytecodes, so the loop
    sees it at its next check.)"""

    def __init__(self):
        self.requested = False
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handle)

    def _handle(self, _signum, _frame):
        self.requested = True
