"""Helpers of the optimiser tests (a module with a unique name, since
several test folders have a conftest)."""

from studio.optimize.settings import AGASettings


def small(**kw) -> AGASettings:
    """A tiny budget: the tests check behaviour, not optimisation quality."""
    base = {"population": 16, "generations": 6, "workers": 1, "seed": 7}
    base.update(kw)
    return AGASettings(**base)


def deterministic(history):
    return [rec.deterministic() for rec in history]


class RecordingMap:
    """An injected order-preserving map (as a cluster engine would be) that
    records every design it was asked to evaluate."""

    def __init__(self, on_call=None):
        self.calls: list[list[tuple[float, ...]]] = []
        self.on_call = on_call

    def __call__(self, fn, xs):
        xs = list(xs)
        self.calls.append(xs)
        if self.on_call is not None:
            self.on_call(len(self.calls))
        return [fn(x) for x in xs]

    @property
    def designs(self):
        return [x for call in self.calls for x in call]


class AnalyticWrapper:
    """The two-variable sphere of studio.optimize.analytic, whose evaluations
    carry ``extra(ev)`` (importable in spawned workers: tests/optimize is on
    sys.path)."""

    def __init__(self):
        from studio.optimize.analytic import AnalyticProblem

        self.inner = AnalyticProblem(n=2)
        self.names, self.lower, self.upper = self.inner.names, self.inner.lower, self.inner.upper
        self.penalty = self.inner.penalty

    def repair(self, x):
        return self.inner.repair(x)

    def extra(self, ev) -> dict:
        raise NotImplementedError

    def evaluate(self, x):
        import dataclasses

        ev = self.inner.evaluate(x)
        return dataclasses.replace(ev, extra=self.extra(ev))

    def describe(self, x):
        return self.inner.describe(x)


class ModulesProblem(AnalyticWrapper):
    """A sphere whose evaluations say which GUI modules their process has loaded."""

    GUI = ("PySide6", "vtk", "vtkmodules", "pyvista", "pyvistaqt")

    def extra(self, ev) -> dict:
        import os
        import sys

        loaded = sorted(m for m in self.GUI if m in sys.modules)
        return {"gui_modules": loaded, "pid": os.getpid()}
