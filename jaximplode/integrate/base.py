"""The interface of a time-stepped system, as :func:`~jaximplode.integrate.simulate` and the
host driver (:func:`~jaximplode.integrate.drive`) use it.

A system is an equinox Module holding everything a step needs (solver, loads, sensors); its
state is a separate pytree. The loop never looks inside either: it calls the methods below.
Every method is traced (pure, static shapes); nothing here runs on the host.
"""

from __future__ import annotations

import abc

import equinox as eqx

from ..errors import InputError

__all__ = ["AbstractSystem"]


class AbstractSystem(eqx.Module):
    """A time-stepped system.

    Subclasses implement the six abstract methods; `bind` has a default.

    - `step(state, t1)`: one step towards the end time `t1` (s), never beyond it; a no-op
      (the same state) once `t1` is reached or once the state has failed.
    - `stable_dt(state)`: the step (s) the system would take from `state` with no end time.
    - `reductions(state)`: a dict of per-step scalars or small arrays (what a history saves).
    - `time(state)`: the state's time (s), a scalar.
    - `result(state)`: the int32 result code of :mod:`jaximplode.results` (0 while valid).
    - `fields(state)`: what a snapshot stores (a pytree of arrays).
    - `bind(params)`: the system with a parameter pytree applied (see its docstring).
    """

    @abc.abstractmethod
    def step(self, state, t1):
        raise NotImplementedError

    @abc.abstractmethod
    def stable_dt(self, state):
        raise NotImplementedError

    @abc.abstractmethod
    def reductions(self, state) -> dict:
        raise NotImplementedError

    @abc.abstractmethod
    def time(self, state):
        raise NotImplementedError

    @abc.abstractmethod
    def result(self, state):
        raise NotImplementedError

    @abc.abstractmethod
    def fields(self, state):
        raise NotImplementedError

    def bind(self, params) -> AbstractSystem:
        """The system with the parameter pytree `params` applied.

        :func:`~jaximplode.integrate.simulate` calls ``system.bind(params)`` inside its
        trace, so a system whose physical inputs come from `params` (e.g. one that builds
        its solver from a ``Params`` pytree) overrides this method and returns a new system;
        `params` is then traced and differentiable. This default is for systems that hold
        their inputs as their own leaves: it accepts only ``params=None`` and returns
        `self`.
        """
        if params is not None:
            raise InputError(
                "params", type(params).__name__, f"None ({type(self).__name__} has no parameters)"
            )
        return self
