"""The closed loop as one compiled right-hand side, generated from the interconnect.

:func:`compile_closed_loop` reads the :class:`~fahv_analysis.system.closed_loop.ClosedLoop`'s
``control.InterconnectedSystem`` (its blocks, their :class:`~fahv_analysis.system.block.
BlockSpec` declarations and the connection map), generates the source of one fused module
(:mod:`fahv_analysis.system.codegen`), writes it to the cache directory under the hash of
its source (so numba's on-disk cache works from an installed package) and imports it. The
parameters are the blocks' own, packed from the interconnect's ``params``
(:attr:`CompiledLoop.p`): change a block parameter in ``cl.system.params`` and both the
python-control path and the compiled path change. Nothing here knows this vehicle's blocks.

The generated functions (:mod:`fahv_analysis.system.loop_interface`) are

``rhs(x, u, p, modes, xdot, sig)``
    ``x`` (n_states,), ``u`` (n_inputs,) float64 or complex128 (complex step); ``p``
    (n_params,) float64; ``modes`` (n_modes,) int64, :data:`AUTO` (the branch follows the
    state, as in the blocks) or a held branch; writes ``xdot`` (n_states,) and ``sig``
    (n_signals,: the external inputs, then every block output, named by
    :attr:`CompiledLoop.signal_names`) of the dtype of ``x``.

and ``modes_from_state``, ``transition``, ``switch_function``, ``enter_mode``,
``surface_values`` and ``divergence`` for engines that hold the branches over a step and
locate the switching surfaces as events (SPEC 4 item 5, erratum E13). Engine kernels that
call them are compiled per loop by :meth:`CompiledLoop.specialize`.

Loop breaks (``breaks=("phi", "delta_e")``) open the loop at the named plant inputs: the
plant reads them from extra inputs appended after the interconnect's, while the signals
``phi`` / ``delta_e`` remain what the controller applies (the loop outputs, SPEC 7.3).

Cache directory: ``$FAHV_CACHE_DIR`` or ``$XDG_CACHE_HOME/fahv-analysis`` or
``~/.cache/fahv-analysis`` (subdirectory ``loops``), else a temporary directory.
"""

from __future__ import annotations

import hashlib
import importlib.util
import inspect
import os
import sys
from collections import OrderedDict
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import control
import numpy as np

from fahv_analysis.system.block import AUTO, interconnect_states, spec_of
from fahv_analysis.system.closed_loop import ClosedLoop
from fahv_analysis.system.codegen import (
    AlgebraicLoopError,
    FastPathUnavailable,
    LoopLayout,
    divergence_reasons,
    generate_source,
    loop_layout,
)

__all__ = [
    "AUTO",
    "AlgebraicLoopError",
    "CompiledLoop",
    "FastPathUnavailable",
    "cache_directory",
    "compile_closed_loop",
]

_INTERFACE_IMPORT = "from fahv_analysis.system.loop_interface import"


def cache_directory() -> Path:
    """Where generated modules are written (module docstring); created if needed."""
    from fahv_analysis.kernel import cache_root, fallback_cache_root

    d = cache_root() / "loops"
    try:
        d.mkdir(parents=True, exist_ok=True)
        if os.access(d, os.W_OK):
            return d
    except OSError:
        pass
    d = fallback_cache_root() / "loops"
    d.mkdir(parents=True, exist_ok=True)
    return d


def load_generated(source: str, stem: str) -> ModuleType:
    """Import ``source`` as a module named after its hash (written once to
    :func:`cache_directory`; atomic, so concurrent processes agree).

    Parameters
    ----------
    source : str
        Python source of the module.
    stem : str
        Prefix of the module name (``fahv_<stem>_<hash>``).
    """
    name = f"fahv_{stem}_{hashlib.sha256(source.encode()).hexdigest()[:20]}"
    mod = sys.modules.get(name)
    if mod is not None:
        return mod
    path = cache_directory() / f"{name}.py"
    if not path.exists() or path.read_text() != source:
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(source)
        os.replace(tmp, path)
    spec = importlib.util.spec_from_file_location(name, path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules[name] = mod
    try:
        spec.loader.exec_module(mod)
    except BaseException:
        del sys.modules[name]
        raise
    return mod


@dataclass(frozen=True)
class Surface:
    """A switching surface of the loop: ``label``; ``w`` depends on the signal ``signal``
    (a block input's source) or on the state index ``state``."""

    label: str
    signal: str | None
    state: int | None


@dataclass(frozen=True)
class CompiledLoop:
    """The generated loop of one :class:`ClosedLoop` (module docstring).

    Attributes
    ----------
    module : module
        The generated module (``rhs``, ``modes_from_state``, ...).
    layout : LoopLayout
        Slots of every block.
    p : ndarray
        Packed parameters of all blocks, from the interconnect's ``params``.
    source : str
        The generated source.
    state_names : tuple of str
        Labels of the entries of ``x`` (the interconnect's states).
    state_scales : ndarray
        Typical magnitude of each state, in its unit (tolerance floors of the engines).

    Pickling sends the source, not the module: the receiving process imports it again
    (the same function of the same numbers).
    """

    module: ModuleType
    layout: LoopLayout
    p: np.ndarray
    source: str
    state_names: tuple[str, ...]
    state_scales: np.ndarray

    def __reduce__(self):
        # a module does not pickle: the loop travels as its generated source (and its
        # layout, parameters, state labels and scales) and the receiving process imports
        # the source again (:func:`load_generated`, under the same hash-derived name)
        return (
            _restore_loop,
            (self.source, self.layout, self.p, self.state_names, self.state_scales),
        )

    @property
    def rhs(self):
        """The fused numba function ``rhs(x, u, p, modes, xdot, sig)``."""
        return self.module.rhs

    @property
    def n_states(self) -> int:
        """Length of ``x``."""
        return self.layout.n_states

    @property
    def n_inputs(self) -> int:
        """Length of ``u`` (the interconnect's inputs and one per loop break)."""
        return self.layout.n_inputs

    @property
    def n_signals(self) -> int:
        """Length of ``sig``."""
        return len(self.layout.signal_names)

    @property
    def n_modes(self) -> int:
        """Length of ``modes``."""
        return self.layout.n_modes

    @property
    def n_surfaces(self) -> int:
        """Number of switching surfaces."""
        return self.layout.n_surfaces

    @property
    def breaks(self) -> tuple[str, ...]:
        """Plant inputs at which the loop is opened."""
        return self.layout.breaks

    @property
    def signal_names(self) -> tuple[str, ...]:
        """Names of the entries of ``sig``."""
        return self.layout.signal_names

    @property
    def mode_names(self) -> tuple[str, ...]:
        """Labels of the mode entries (event names)."""
        return tuple(sw.label for s in self.layout.blocks for sw in s.spec.switches)

    @property
    def divergence_reasons(self) -> tuple[str, ...]:
        """Messages of the codes of ``divergence``."""
        return divergence_reasons(self.layout)

    @property
    def surfaces(self) -> tuple[Surface, ...]:
        """The switching surfaces, in the order of ``surface_values``."""
        out = []
        for s in self.layout.blocks:
            for sf in s.spec.surfaces:
                if sf.source == "state":
                    out.append(Surface(sf.label, None, s.x[0] + sf.index))
                else:
                    terms = s.sources[sf.index]
                    signal = self.signal_names[terms[0][2]] if len(terms) == 1 else None
                    out.append(Surface(sf.label, signal, None))
        return tuple(out)

    def auto_modes(self) -> np.ndarray:
        """A mode vector with every entry :data:`AUTO`."""
        return np.full(self.n_modes, AUTO, dtype=np.int64)

    def evaluate(
        self, x: np.ndarray, u: np.ndarray, modes: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """``(xdot, signals)`` at ``(x, u)`` (modes :data:`AUTO` unless given).

        Parameters
        ----------
        x : ndarray
            State, shape ``(n_states,)``, in the units of :attr:`state_names`; float64 or
            complex128 (complex step).
        u : ndarray
            Inputs, shape ``(n_inputs,)`` (the interconnect's, then one per loop break).
        modes : ndarray, optional
            Branch of each switch, shape ``(n_modes,)`` int64; default all :data:`AUTO`.

        Returns
        -------
        xdot : ndarray
            State derivative (units of the state per second).
        signals : ndarray
            Every signal of the loop, named by :attr:`signal_names`.
        """
        x = np.asarray(x)
        dtype = np.complex128 if np.iscomplexobj(x) or np.iscomplexobj(u) else np.float64
        x = np.ascontiguousarray(x, dtype=dtype)
        u = np.ascontiguousarray(u, dtype=dtype)
        if x.shape != (self.n_states,) or u.shape != (self.n_inputs,):
            raise ValueError(
                f"state/input shapes {x.shape}/{u.shape}, expected "
                f"({self.n_states},)/({self.n_inputs},)"
            )
        m = self.auto_modes() if modes is None else np.ascontiguousarray(modes, np.int64)
        xdot = np.zeros(self.n_states, dtype=dtype)
        sig = np.zeros(self.n_signals, dtype=dtype)
        self.module.rhs(x, u, self.p, m, xdot, sig)
        return xdot, sig

    def outputs(self, sig: np.ndarray) -> np.ndarray:
        """The interconnect's outputs from a signal vector."""
        return sig[list(self.layout.output_signals)]

    def signal_index(self, name: str) -> int:
        """Index of a named signal in ``sig``."""
        try:
            return self.signal_names.index(name)
        except ValueError:
            raise KeyError(f"no signal {name!r} in the closed loop") from None

    def signal(self, sig: np.ndarray, name: str):
        """One named signal of a signal vector.

        Parameters
        ----------
        sig : ndarray
            A signal vector of :meth:`evaluate`.
        name : str
            The signal's name (one of :attr:`signal_names`).
        """
        return sig[self.signal_index(name)]

    def modes_at(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The branches the state selects at ``(x, u)``.

        Parameters
        ----------
        x : ndarray
            State, shape ``(n_states,)``.
        u : ndarray
            Inputs, shape ``(n_inputs,)``.

        Returns
        -------
        ndarray
            The mode vector (int64, shape ``(n_modes,)``).
        """
        _, sig = self.evaluate(x, u)
        modes = self.auto_modes()
        self.module.modes_from_state(
            np.ascontiguousarray(x, float), np.ascontiguousarray(u, float), self.p, sig, modes
        )
        return modes

    def surface_values(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The switching functions at ``(x, u)`` (zero on each of :attr:`surfaces`).

        Parameters
        ----------
        x : ndarray
            State, shape ``(n_states,)``.
        u : ndarray
            Inputs, shape ``(n_inputs,)``.

        Returns
        -------
        ndarray
            One value per surface, in the unit of the signal or state it tests.
        """
        x = np.ascontiguousarray(x, float)
        u = np.ascontiguousarray(u, float)
        _, sig = self.evaluate(x, u)
        w = np.zeros(self.n_surfaces)
        self.module.surface_values(x, u, self.p, sig, w)
        return w

    def specialize(self, template: ModuleType) -> ModuleType:
        """A copy of the engine module ``template`` bound to this loop: its line
        ``from fahv_analysis.system.loop_interface import ...`` imports from the generated
        module instead (compiled and cached by numba once per loop structure)."""
        src = inspect.getsource(template)
        if src.count(_INTERFACE_IMPORT) != 1:
            raise ValueError(
                f"{template.__name__}: needs exactly one line {_INTERFACE_IMPORT!r} ..."
            )
        src = src.replace(_INTERFACE_IMPORT, f"from {self.module.__name__} import")
        stem = template.__name__.rsplit(".", 1)[-1]
        return load_generated(src, stem)


def _restore_loop(
    source: str,
    layout: LoopLayout,
    p: np.ndarray,
    state_names: tuple[str, ...],
    state_scales: np.ndarray,
) -> CompiledLoop:
    """A pickled :class:`CompiledLoop` again: its generated source imported in this process."""
    return CompiledLoop(
        load_generated(source, "loop"), layout, p, source, state_names, state_scales
    )


_GENERATED: OrderedDict = OrderedDict()
_GENERATED_SIZE = 32


def _generated_loop(
    system: control.InterconnectedSystem, breaks: tuple[str, ...]
) -> tuple[LoopLayout, str, ModuleType]:
    """Layout, generated source and module of an interconnect's structure, remembered.

    Every study rebuilds the closed loop at each operating point with other parameter
    values but the same structure; laying it out and generating its source again took
    about 4 ms per call (three quarters of it in :func:`loop_layout`), i.e. 0.6 of 2 s of
    an 8 x 8 envelope. The key is the structure the layout reads: the blocks' declarations
    (by identity; the cache holds them, so an identity cannot be reused while its entry
    lives, and a hit is checked against them), the block names, the interconnect's signal
    names, connection, input and output maps, and the loop breaks. Parameter values are
    not part of the layout (they are packed per call).
    """
    subs = tuple(system.syslist)
    specs = tuple(spec_of(sub) for sub in subs)
    key = (
        tuple(id(spec) for spec in specs),
        tuple(str(sub.name) for sub in subs),
        str(system.name),
        tuple(system.input_labels),
        tuple(system.output_labels),
        system.nstates,
        breaks,
        *(
            (m.shape, np.ascontiguousarray(m, dtype=float).tobytes())
            for m in (system.connect_map, system.input_map, system.output_map)
        ),
    )
    hit = _GENERATED.get(key)
    if hit is not None and all(a is b for a, b in zip(hit[0], specs, strict=True)):
        _GENERATED.move_to_end(key)
        return hit[1], hit[2], hit[3]
    layout = loop_layout(system, breaks)
    source = generate_source(layout)
    module = load_generated(source, "loop")
    _GENERATED[key] = (specs, layout, source, module)
    while len(_GENERATED) > _GENERATED_SIZE:
        _GENERATED.popitem(last=False)
    return layout, source, module


def compile_closed_loop(
    cl: ClosedLoop, breaks: tuple[str, ...] = (), params: dict | None = None
) -> CompiledLoop:
    """The generated compiled loop of a closed loop.

    Parameters
    ----------
    cl : ClosedLoop
        Every block made from a :class:`~fahv_analysis.system.block.BlockSpec`
        (otherwise :class:`FastPathUnavailable`, naming the block).
    breaks : tuple of str
        Open the loop at these plant inputs (``"phi"``, ``"delta_e"``; module docstring).
    params : dict, optional
        Parameter values overriding ``cl.system.params`` (keys ``"<block>.<name>"``).

    Returns
    -------
    CompiledLoop
    """
    layout, source, module = _generated_loop(cl.system, tuple(breaks))
    values = dict(cl.system.params)
    if params:
        unknown = sorted(set(params) - set(values))
        if unknown:
            raise KeyError(f"unknown parameters {unknown}")
        values.update(params)
    p = np.concatenate([np.zeros(0)] + [s.spec.pack(values) for s in layout.blocks])
    entries = interconnect_states(cl.system)
    return CompiledLoop(
        module,
        layout,
        np.ascontiguousarray(p, dtype=np.float64),
        source,
        tuple(e.label for e in entries),
        np.array([e.spec.scale for e in entries]),
    )
