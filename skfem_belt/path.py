"""Reference centrelines: lines, circular arcs and chains of them.

A path is parametrised by its arc length s in [0, length].  It provides the position r(s), the
unit tangent r'(s) and the signed geometric curvature (positive when the path turns counter-
clockwise).  The mesh puts its nodes at arc lengths along a path and sets the ANCF DOFs to
r and r' there exactly, so the reference configuration is the path itself.  Units: metres.
"""
from dataclasses import dataclass

import numpy as np


def _as_point(p, name):
    p = np.asarray(p, dtype=float)
    if p.shape != (2,) or not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be two finite numbers [x, y], got {p!r}")
    return p


@dataclass(frozen=True)
class Line:
    """Straight segment from ``start`` to ``end``."""

    start: np.ndarray
    end: np.ndarray

    def __post_init__(self):
        object.__setattr__(self, "start", _as_point(self.start, "line start"))
        object.__setattr__(self, "end", _as_point(self.end, "line end"))
        if self.length <= 0.0:
            raise ValueError("a line needs distinct start and end points")

    @property
    def length(self):
        return float(np.hypot(*(self.end - self.start)))

    def point(self, s):
        s = np.atleast_1d(s).astype(float)
        return self.start[:, None] + np.outer(self.end - self.start, s / self.length)

    def tangent(self, s):
        s = np.atleast_1d(s).astype(float)
        return np.outer((self.end - self.start) / self.length, np.ones_like(s))

    def curvature(self, s):
        return np.zeros_like(np.atleast_1d(s).astype(float))


@dataclass(frozen=True)
class Arc:
    """Circular arc about ``center``; ``sweep`` [rad] > 0 turns counter-clockwise."""

    center: np.ndarray
    radius: float
    start_angle: float
    sweep: float

    def __post_init__(self):
        object.__setattr__(self, "center", _as_point(self.center, "arc center"))
        if not self.radius > 0.0:
            raise ValueError(f"an arc needs a positive radius, got {self.radius!r}")
        if self.sweep == 0.0:
            raise ValueError("an arc needs a non-zero sweep angle")

    @property
    def length(self):
        return abs(self.sweep) * self.radius

    def _angle(self, s):
        return self.start_angle + np.sign(self.sweep) * np.atleast_1d(s).astype(float) / self.radius

    def point(self, s):
        phi = self._angle(s)
        return self.center[:, None] + self.radius * np.array([np.cos(phi), np.sin(phi)])

    def tangent(self, s):
        phi = self._angle(s)
        return np.sign(self.sweep) * np.array([-np.sin(phi), np.cos(phi)])

    def curvature(self, s):
        return np.full_like(np.atleast_1d(s).astype(float), np.sign(self.sweep) / self.radius)


class Chain:
    """Segments joined end to start with continuous tangent; closed if the last meets the first."""

    def __init__(self, segments, tol=1e-9):
        self.segments = tuple(segments)
        if not self.segments:
            raise ValueError("a chain needs at least one segment")
        lengths = np.array([seg.length for seg in self.segments])
        self.breaks = np.concatenate(([0.0], np.cumsum(lengths)))
        scale = self.breaks[-1]
        for k, (a, b) in enumerate(zip(self.segments[:-1], self.segments[1:])):
            _check_joint(a, b, tol * scale, f"segments {k} and {k + 1}")
        first, last = self.segments[0], self.segments[-1]
        gap = np.hypot(*(_end_point(last) - first.point(0.0)[:, 0]))
        self.closed = bool(gap <= tol * scale)
        if self.closed:
            _check_joint(last, first, tol * scale, "the last and the first segment")

    @property
    def length(self):
        return float(self.breaks[-1])

    def segment_index(self, s):
        """Index of the segment that contains each arc length (a joint belongs to the next one)."""
        s = np.asarray(s, dtype=float)
        return np.clip(np.searchsorted(self.breaks, s, side="right") - 1, 0, len(self.segments) - 1)

    def _evaluate(self, name, s, rows):
        s = np.atleast_1d(np.asarray(s, dtype=float))
        index = self.segment_index(s)
        out = np.empty((rows, s.size)) if rows else np.empty(s.size)
        for k, seg in enumerate(self.segments):
            sel = index == k
            if np.any(sel):
                out[..., sel] = getattr(seg, name)(s[sel] - self.breaks[k])
        return out

    def point(self, s):
        return self._evaluate("point", s, 2)

    def tangent(self, s):
        return self._evaluate("tangent", s, 2)

    def curvature(self, s):
        return self._evaluate("curvature", s, 0)


def _end_point(segment):
    return segment.point(segment.length)[:, 0]


def _check_joint(a, b, tol, where):
    gap = np.hypot(*(_end_point(a) - b.point(0.0)[:, 0]))
    kink = np.hypot(*(a.tangent(a.length)[:, 0] - b.tangent(0.0)[:, 0]))
    if gap > tol or kink > 1e-7:
        raise ValueError(f"path {where} do not join smoothly (gap {gap:.3g} m, "
                         f"tangent jump {kink:.3g}); a belt centreline must be C1")


def line(start, end):
    return Chain([Line(start, end)])


def arc(center, radius, start_angle, sweep):
    return Chain([Arc(center, radius, start_angle, sweep)])


def circle(center, radius, start_angle=-0.5 * np.pi):
    """Closed counter-clockwise circle, starting at ``start_angle`` (default: the bottom)."""
    return Chain([Arc(center, radius, start_angle, 2.0 * np.pi)])
