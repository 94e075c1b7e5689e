"""Block declarations: every block kind says, once, what it is.

A :class:`BlockSpec` lists a block's inputs, outputs and states (with initial values,
scales, roles and divergence bounds), its parameters (the values in the
``control.NonlinearIOSystem``'s ``params``, keyed ``"<block>.<name>"`` by
:func:`~fahv_analysis.system.blocks.base.block_params`), its numba kernels and its
switching functions. :func:`make_system` turns a spec into the python-control block whose
``updfcn``/``outfcn`` call the same kernels, and keeps the spec on the system
(:func:`spec_of`). The compiled closed loop (:mod:`fahv_analysis.system.codegen`) is
generated from the interconnect's blocks by reading their specs; engines, linearization,
operating points, diagrams and verification read roles and scales from them.

Kernel signatures (numba functions, ``x``, ``u`` float or complex arrays; ``p`` the
block's packed float64 parameter vector, :meth:`BlockSpec.pack`; ``modes`` the block's
int64 branch vector, :data:`AUTO` meaning "the branch the state selects"):

``update(t, x, u, p, modes, xdot)``
    writes the state derivative.
``output(t, x, u, p, modes, y)``
    writes the outputs.
``output_update(t, x, u, p, modes, y, xdot)``
    optional, both at once (e.g. to evaluate an RBF basis once); used by the compiled loop
    for blocks with direct feedthrough, whose inputs are all known when the outputs are
    evaluated. It must compute exactly what ``output`` and ``update`` compute.
``mode(t, x, u, p, modes)``
    writes the branches the state selects (what :data:`AUTO` does).
``transition(t, x0, x, u, p, old, new)``
    branches to switch to at the end of a step held in ``old`` from ``x0`` to ``x``
    (default: :attr:`BlockSpec.mode` at ``x``).
``guard(q, old, new, x0, x, u, p) -> float``
    a function of the state that changes sign where branch ``q`` goes from ``old`` to
    ``new`` (located as an event).
``enter(q, old, new, x0, x, p)``
    acts on the state when the branch changes (e.g. the printed sigma is put on its band).
``surfaces(t, x, u, p, w)``
    the switching functions of :attr:`BlockSpec.surfaces` (zero on each surface).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import control
import numpy as np

#: the branch "follow the state" of a mode entry
AUTO = 99

# ---- roles of states ----
ROLE_PLANT = "plant"
ROLE_REFERENCE = "reference"
ROLE_FILTER = "filter"
ROLE_ADAPTIVE = "adaptive weight"
ROLE_ROBUST = "robust term"
ROLE_SIGMA = "auxiliary sigma"
ROLE_VANISHING = "vanishing at equilibrium"
ROLE_FLEXIBLE = "flexible mode"
#: an integrator of a tracking error (integral action): solved for at an equilibrium,
#: where the integrated error vanishes (:mod:`fahv_analysis.linear.operating_point`)
ROLE_INTEGRAL = "integral action"
ROLES = (ROLE_PLANT, ROLE_REFERENCE, ROLE_FILTER, ROLE_ADAPTIVE, ROLE_ROBUST, ROLE_SIGMA,
         ROLE_VANISHING, ROLE_FLEXIBLE, ROLE_INTEGRAL)  # fmt: skip


@dataclass(frozen=True)
class StateSpec:
    """One state of a block.

    Attributes
    ----------
    name : str
        Local name (the interconnect labels it ``<block>_<name>``).
    scale : float
        Typical magnitude (absolute tolerances, difference steps) [units of the state].
    initial : float or str
        Initial value, or the name of a signal of the closed loop whose value at the start
        the state takes (a command filter starts at its command).
    roles : frozenset of str
        Members of :data:`ROLES`.
    signal : str or None
        The output signal equal to this state, if any.
    bounds : (float, float) or None
        Range outside which a simulation is declared diverged.
    label : str
        Human-readable name (diagrams, reports).
    """

    name: str
    scale: float = 1.0
    initial: float | str = 0.0
    roles: frozenset[str] = frozenset()
    signal: str | None = None
    bounds: tuple[float, float] | None = None
    label: str = ""

    def __post_init__(self) -> None:
        unknown = set(self.roles) - set(ROLES)
        if unknown:
            raise ValueError(f"state {self.name!r}: unknown roles {sorted(unknown)}")
        object.__setattr__(self, "roles", frozenset(self.roles))


@dataclass(frozen=True)
class SurfaceSpec:
    """A switching surface: ``w = 0`` (values written by the block's ``surfaces`` kernel).

    Attributes
    ----------
    label : str
        E.g. ``"phi_c = upper limit"``.
    source : {"input", "state"}
        What ``w`` is a function of (for the gradient of ``w``).
    index : int
        Local input or state index.
    """

    label: str
    source: str
    index: int


@dataclass(frozen=True)
class SwitchSpec:
    """A branch variable (one entry of the mode vector).

    Attributes
    ----------
    label : str
        E.g. ``"saturation phi"`` (event names).
    branches : tuple of int
        The branch codes.
    """

    label: str
    branches: tuple[int, ...]


@dataclass(frozen=True)
class BlockSpec:
    """The declaration of one block (module docstring).

    Attributes
    ----------
    kind : str
        Block kind (``"saturation"``, ``"command filter"``, ``"plant"``, ...).
    name : str
        Block name (unique in a closed loop).
    inputs, outputs : tuple of str
        Signal names.
    states : tuple of StateSpec
    params : mapping
        Parameter values (unprefixed names) as given to the system's ``params``.
    packed : tuple of str
        Names of the parameters packed, in order, into the kernel vector ``p``.
    update, output : numba functions or None
        Kernels (module docstring); ``None``: no states / no outputs.
    output_update : numba function or None
        Optional fused kernel (module docstring).
    feedthrough : bool
        Whether an output depends on an input at the same instant.
    direct_inputs : tuple of str, optional
        With feedthrough: the inputs the outputs depend on (default: all); the others
        (read by the update or the switching only) may close a loop through this block.
    switches : tuple of SwitchSpec
    surfaces : tuple of SurfaceSpec
    mode, transition, guard, enter, surface_values : numba functions or None
        Switching kernels (module docstring).
    description : str
        One line for diagrams (e.g. ``"saturation (21)"``).
    time_invariant : bool
        The compiled loop passes ``t = 0`` to the kernels; it refuses blocks with False.
    """

    kind: str
    name: str
    inputs: tuple[str, ...]
    outputs: tuple[str, ...]
    states: tuple[StateSpec, ...] = ()
    params: Mapping[str, object] = field(default_factory=dict)
    packed: tuple[str, ...] = ()
    update: Callable | None = None
    output: Callable | None = None
    feedthrough: bool = True
    direct_inputs: tuple[str, ...] | None = None
    output_update: Callable | None = None
    switches: tuple[SwitchSpec, ...] = ()
    surfaces: tuple[SurfaceSpec, ...] = ()
    mode: Callable | None = None
    transition: Callable | None = None
    guard: Callable | None = None
    enter: Callable | None = None
    surface_values: Callable | None = None
    description: str = ""
    time_invariant: bool = True

    def __deepcopy__(self, memo: dict) -> BlockSpec:
        """A declaration is immutable: copies of a block (``sys.copy()``) share it."""
        return self

    def __reduce__(self):
        """Pickled by its fields (the parameters' read-only view as a dict), so that a
        closed loop travels to worker processes."""
        values = {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.init}
        values["params"] = dict(self.params)
        return (_rebuild_spec, (values,))

    def __post_init__(self) -> None:
        object.__setattr__(self, "inputs", tuple(self.inputs))
        object.__setattr__(self, "outputs", tuple(self.outputs))
        object.__setattr__(self, "states", tuple(self.states))
        object.__setattr__(self, "params", MappingProxyType(dict(self.params)))
        if self.direct_inputs is not None:
            bad = [n for n in self.direct_inputs if n not in self.inputs]
            if bad:
                raise ValueError(f"block {self.name!r}: direct inputs {bad} are not inputs")
        missing = [n for n in self.packed if n not in self.params]
        if missing:
            raise ValueError(f"block {self.name!r}: packed parameters {missing} not in params")
        if self.states and self.update is None:
            raise ValueError(f"block {self.name!r}: has states but no update kernel")
        if self.switches and (self.mode is None or self.guard is None):
            raise ValueError(f"block {self.name!r}: switches need mode and guard kernels")
        if self.surfaces and self.surface_values is None:
            raise ValueError(f"block {self.name!r}: surfaces need a surface_values kernel")

    def key(self, name: str) -> str:
        """The key of parameter ``name`` in the system's (and the interconnect's) params."""
        return f"{self.name}.{name}"

    def prefixed_params(self) -> dict[str, object]:
        """The parameters keyed ``"<block>.<name>"`` (the system's ``params``)."""
        return {self.key(k): v for k, v in self.params.items()}

    def pack(self, params: Mapping[str, object] | None = None) -> np.ndarray:
        """The kernel parameter vector ``p`` from ``params`` (prefixed keys; missing keys
        take the declared values)."""
        parts = []
        for n in self.packed:
            v = self.params[n] if params is None else params.get(self.key(n), self.params[n])
            parts.append(_packed_value(v))
        if not parts:
            return np.zeros(0)
        return np.concatenate(parts)

    @property
    def direct(self) -> tuple[int, ...]:
        """Indices of the inputs the outputs depend on at the same instant."""
        if not self.feedthrough:
            return ()
        if self.direct_inputs is None:
            return tuple(range(len(self.inputs)))
        return tuple(self.inputs.index(n) for n in self.direct_inputs)

    @property
    def n_modes(self) -> int:
        """Entries of the mode vector."""
        return len(self.switches)


def _packed_value(v: object) -> np.ndarray:
    packed = getattr(v, "packed", None)  # e.g. an RBFNetwork packs itself
    if packed is not None:
        return np.asarray(packed, dtype=np.float64)
    return np.atleast_1d(np.asarray(v, dtype=np.float64)).ravel()


def auto_modes(n: int) -> np.ndarray:
    """A mode vector of ``n`` entries, all :data:`AUTO`.

    Parameters
    ----------
    n : int
        Number of mode entries.
    """
    return np.full(n, AUTO, dtype=np.int64)


def make_system(spec: BlockSpec) -> control.NonlinearIOSystem:
    """The python-control block of a spec; ``updfcn``/``outfcn`` call the spec's kernels
    with the parameters packed from the ``params`` python-control passes (so a parameter
    changed in the interconnect's ``params`` reaches the kernels).

    Parameters
    ----------
    spec : BlockSpec
        The declaration; kept on the system as ``block_spec`` (:func:`spec_of`).
    """
    nx, ny = len(spec.states), len(spec.outputs)
    modes = auto_modes(spec.n_modes)

    def _arrays(x, u):
        dtype = np.result_type(np.asarray(x).dtype, np.asarray(u).dtype, np.float64)
        return np.asarray(x, dtype=dtype), np.asarray(u, dtype=dtype), dtype

    updfcn = None
    if nx:

        def updfcn(t, x, u, params):
            xx, uu, dtype = _arrays(x, u)
            out = np.empty(nx, dtype=dtype)
            spec.update(float(t), xx, uu, spec.pack(params), modes, out)
            return out

    def outfcn(t, x, u, params):
        xx, uu, dtype = _arrays(x, u)
        out = np.empty(ny, dtype=dtype)
        if spec.output is not None:
            spec.output(float(t), xx, uu, spec.pack(params), modes, out)
        return out

    sys = control.nlsys(
        updfcn,
        outfcn,
        inputs=list(spec.inputs),
        outputs=list(spec.outputs),
        states=[s.name for s in spec.states] if nx else None,
        name=spec.name,
        params=spec.prefixed_params(),
    )
    sys.block_spec = spec
    return sys


def _rebuild_spec(values: dict) -> BlockSpec:
    return BlockSpec(**values)


def spec_of(system: control.InputOutputSystem) -> BlockSpec | None:
    """The :class:`BlockSpec` a system was made from, or ``None`` (a block without
    declaration, e.g. a user's plain ``control.nlsys``).

    Parameters
    ----------
    system : control.InputOutputSystem
        A block.
    """
    return getattr(system, "block_spec", None)


@dataclass(frozen=True)
class StateEntry:
    """A state of an interconnect with its block and declaration."""

    index: int
    label: str
    block: str
    spec: StateSpec | None


def interconnect_states(sys: control.InterconnectedSystem) -> list[StateEntry]:
    """Every state of an interconnect with its block and :class:`StateSpec` (``None`` for
    blocks without a declaration), in the interconnect's order.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        The interconnect.
    """
    labels = list(sys.state_labels)
    out: list[StateEntry] = []
    k = 0
    for sub in sys.syslist:
        spec = spec_of(sub)
        for j in range(sub.nstates):
            out.append(StateEntry(k, labels[k], sub.name, None if spec is None else spec.states[j]))
            k += 1
    if k != len(labels):
        raise RuntimeError("interconnect states are not the concatenation of its blocks'")
    return out


def state_label(block: str, state: str) -> str:
    """The interconnect's label of a block's state (python-control: ``<block>_<state>``).

    Parameters
    ----------
    block, state : str
        Block name and the state's local name.
    """
    return f"{block}_{state}"


def state_scales(sys: control.InterconnectedSystem) -> np.ndarray:
    """Typical magnitude of every state of an interconnect (1 where undeclared).

    Parameters
    ----------
    sys : control.InterconnectedSystem
        The interconnect.
    """
    return np.array([1.0 if e.spec is None else e.spec.scale for e in interconnect_states(sys)])


def states_with_role(sys: control.InterconnectedSystem, role: str) -> list[StateEntry]:
    """The states of an interconnect that carry ``role``.

    Parameters
    ----------
    sys : control.InterconnectedSystem
        The interconnect.
    role : str
        One of :data:`ROLES`.
    """
    if role not in ROLES:
        raise ValueError(f"unknown role {role!r}; expected one of {ROLES}")
    return [e for e in interconnect_states(sys) if e.spec is not None and role in e.spec.roles]
