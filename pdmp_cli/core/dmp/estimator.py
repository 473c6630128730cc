"""What every method's estimator shares: hyperparameters from the method table (scikit-learn's
convention: stored as given, resolved and checked at fit), the learned state a model file holds,
and the length of a rollout.

Subclasses: :class:`~pdmp_cli.core.dmp.quaternion_dmp.PeriodicQuaternionDmp` (RMP-DMP, QP-DMP) and
:class:`~pdmp_cli.core.methods.spd.SpdDmp`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, ClassVar

import numpy as np

from pdmp_cli.core.dmp.rollout import CYCLES, DURATION, FREQUENCY_SCALE, RATE
from pdmp_cli.core.errors import InputError, NotFittedError
from pdmp_cli.core.methods import METHODS, method_spec
from pdmp_cli.core.schema import Param, ParameterError, numpydoc, resolve

__all__ = ["Estimator"]


class Estimator(ABC):
    """Keyword hyperparameters are those of the method's schema in
    :data:`pdmp_cli.core.methods.METHODS` (listed in each subclass's docstring)."""

    method: ClassVar[str] = ""

    FIT_OPTIONS: ClassVar[frozenset[str] | None] = None
    """The fit options (:class:`~pdmp_cli.core.options.FitOptions` fields) ``fit`` honours;
    None: every one. ``pdmp fit`` refuses the others before reading any data."""

    STATE: ClassVar[dict[str, tuple[tuple[int | str, ...], str]]] = {}
    """What ``fit`` learns, by name (the attribute has a trailing ``_``): shape (a string stands
    for a dimension of :meth:`dimensions`) and kind (``quaternion``: unit, w x y z; ``seconds``,
    ``hertz``: positive scalars; ``vector``: finite numbers; ``spd``: a symmetric positive-definite
    matrix). The model file stores it under ``"state"`` without a key list of its own."""

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if cls.method in METHODS:  # the documentation of the hyperparameters is the schema's
            cls.__doc__ = (cls.__doc__ or "") + numpydoc(METHODS[cls.method].params)

    def __init__(self, **hyperparameters: Any) -> None:
        spec = method_spec(self.method)
        names = {p.name for p in spec.params}
        for key in hyperparameters:
            if key not in names:
                raise ParameterError(
                    key, f"not an option of method {self.method} (options: {', '.join(names)})"
                )
        for p in spec.params:
            setattr(self, p.name, hyperparameters.get(p.name, p.default))

    @property
    def kind(self) -> str:
        """What the method learns: :data:`~pdmp_cli.core.methods.ORIENTATION` or
        :data:`~pdmp_cli.core.methods.MATRIX` (the method table's entry says)."""
        return method_spec(self.method).kind

    @classmethod
    def schema(cls) -> tuple[Param, ...]:
        """The method's hyperparameters (:class:`~pdmp_cli.core.schema.Param`)."""
        return method_spec(cls.method).params

    @classmethod
    def integrators(cls) -> tuple[str, ...]:
        """The integrators the method offers, its default first."""
        return method_spec(cls.method).param("integrator").choices

    def get_params(self) -> dict[str, Any]:
        """The hyperparameters as given (``None``: the schema's rule)."""
        return {p.name: getattr(self, p.name) for p in self.schema()}

    def resolved_hyperparameters(self) -> dict[str, Any]:
        """Hyperparameters with every default filled in and checked against the schema
        (:class:`~pdmp_cli.core.schema.ParameterError` names the first bad one)."""
        return resolve(self.schema(), self.get_params(), owner=f"method {self.method}")

    def _forget(self) -> None:
        """Drop what was derived from the learned state (attributes named ``_cache_...``): a
        new fit, or an online update of the state, makes them stale."""
        for key in [k for k in self.__dict__ if k.startswith("_cache_")]:
            del self.__dict__[key]

    def _check_fitted(self) -> None:
        if not hasattr(self, "weights_"):
            raise NotFittedError(f"this {type(self).__name__} is not fitted yet; call fit first")

    # -- what a method must supply -----------------------------------------------------------------
    @abstractmethod
    def fit(self, demo: Any, *, period: float | None = None, **options: Any) -> Any:
        """Learn from a demonstration (or several); returns ``self``. ``period`` in seconds
        (None: the period rule's estimate)."""

    @abstractmethod
    def rollout(self, **request: Any) -> Any:
        """Reproduce the learned cycle (``cycles=`` or ``duration=`` s, ``rate=`` Hz,
        ``frequency_scale=``, ...), checked against the declared rollout bounds."""

    # -- learned state (what a model file stores) -------------------------------------------------
    @classmethod
    def dimensions(cls, hp: dict[str, Any]) -> dict[str, int]:
        """The sizes the shapes of :attr:`STATE` name, from resolved hyperparameters."""
        return {k: v for k, v in hp.items() if isinstance(v, int) and not isinstance(v, bool)}

    @classmethod
    def state_shape(cls, name: str, hp: dict[str, Any]) -> tuple[int, ...]:
        """The shape of learned array ``name`` under hyperparameters ``hp``."""
        dims = cls.dimensions(hp)
        return tuple(dims[d] if isinstance(d, str) else d for d in cls.STATE[name][0])

    def learned_state(self) -> dict[str, np.ndarray | float]:
        """Everything ``fit`` learned (:attr:`STATE`), as arrays and floats."""
        self._check_fitted()
        return {name: getattr(self, name + "_") for name in self.STATE}

    @classmethod
    def from_learned_state(cls, hyperparameters: dict[str, Any], state: dict[str, Any]) -> Any:
        """Rebuild a fitted estimator from hyperparameters and :meth:`learned_state` output
        (e.g. a model file); shapes are checked against :attr:`STATE`."""
        est = cls(**hyperparameters)
        est.hp_ = est.resolved_hyperparameters()
        for name, (shape, _) in cls.STATE.items():
            value = np.asarray(state[name], dtype=float)
            want = cls.state_shape(name, est.hp_)
            if value.shape != want:
                raise InputError(f"state {name}: expected shape {want}, got {value.shape}")
            setattr(est, name + "_", float(value) if not shape else value)
        return est

    # -- rollout length ------------------------------------------------------------------------
    def _forcing_weights(self, grid: np.ndarray, target: np.ndarray) -> np.ndarray:
        """Kernel weights (N, d) for forcing ``target`` (n, d) at phases ``grid`` (rad), by
        the fitted hyperparameters' regression
        (:func:`~pdmp_cli.core.dmp.regression.fit_weights`)."""
        from pdmp_cli.core.dmp.regression import fit_weights

        hp = self.hp_
        return fit_weights(
            grid,
            target,
            hp["n_basis"],
            hp["h"],
            method=hp["regression"],
            ridge=hp["ridge"],
            forgetting=hp["forgetting"],
        )

    def samples_for(
        self,
        *,
        cycles: float | None = None,
        duration: float | None = None,
        rate: float | None = None,
        frequency_scale: float = 1.0,
    ) -> tuple[int, float]:
        """``(n_samples, dt)`` of a rollout ``cycles`` long (default 1) or ``duration`` seconds
        long, at ``rate`` Hz (default: the demonstration's), samples at ``t = k dt`` for
        ``0 <= t < length`` (at least one)."""
        self._check_fitted()
        if cycles is not None and duration is not None:
            raise InputError("length: give cycles or duration, not both")
        rate = self.rate_hz_ if rate is None else RATE.check(rate)
        frequency_scale = FREQUENCY_SCALE.check(frequency_scale)
        if duration is None:
            played = self.period_ / frequency_scale
            length = (1.0 if cycles is None else CYCLES.check(cycles)) * played
        else:
            length = DURATION.check(duration)
        return max(1, round(length * rate)), 1.0 / rate
