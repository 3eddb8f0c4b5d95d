"""Paths joined end to end (lines and arcs, or any other paths), G1-continuous."""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Sequence

import numpy as np
from numpy.typing import ArrayLike

from varact._validation import as_finite_array, as_finite_float, check_positive
from varact.errors import ValidationError
from varact.guidance.paths.arc import Arc
from varact.guidance.paths.base import Path
from varact.guidance.paths.line import Line

__all__ = ["Composite"]


class Composite(Path):
    """Segments joined end to end into one path, parametrised by total arc length.

    Parameters
    ----------
    segments
        The pieces in order (typically :class:`Line` and :class:`Arc`; any open
        :class:`Path` works). Each must start where the previous one ends (position within
        ``position_tolerance``) with the same tangent heading (within ``heading_tolerance``,
        modulo 2 pi): G1 continuity. Curvature may jump at a joint (line to arc).
    closed
        ``None`` (default): closed when the last segment ends at the first one's start with
        the same heading; ``True`` demands it (and raises otherwise); ``False`` keeps it open.
    position_tolerance
        [m], default 1e-6.
    heading_tolerance
        [rad], default 1e-6.

    Notes
    -----
    The heading is made continuous across joints (a segment whose heading differs from its
    predecessor's by a multiple of 2 pi is shifted), so ``theta_c`` is unwrapped along the
    whole path.
    """

    def __init__(
        self,
        segments: Iterable[Path],
        closed: bool | None = None,
        position_tolerance: float = 1e-6,
        heading_tolerance: float = 1e-6,
    ):
        pieces = list(segments)
        if not pieces:
            raise ValidationError("segments", "at least one path segment", pieces)
        for index, piece in enumerate(pieces):
            if not isinstance(piece, Path):
                raise ValidationError(f"segments[{index}]", "a Path (Line, Arc, ...)", piece)
            if piece.closed:
                raise ValidationError(f"segments[{index}]", "an open path segment", piece,
                                      "A closed path cannot be followed by another segment.")
        tol_p = check_positive("position_tolerance", position_tolerance)
        tol_h = check_positive("heading_tolerance", heading_tolerance)
        offsets = [0.0]
        shifts = [0.0]
        for index in range(1, len(pieces)):
            before, after = pieces[index - 1], pieces[index]
            end = before._local(before.length)
            first = after._local(0.0)
            gap = math.hypot(first[0] - end[0], first[1] - end[1])
            if gap > tol_p:
                raise ValidationError(
                    f"segments[{index}]",
                    f"a start point within {tol_p:g} m of the end of segment {index - 1} "
                    f"({end[0]:.6g}, {end[1]:.6g})",
                    f"({first[0]:.6g}, {first[1]:.6g}), {gap:.3g} m away",
                    "Segments must join end to end (G0).",
                )
            heading_end = end[2] + shifts[-1]
            turns = round((heading_end - first[2]) / (2.0 * math.pi))
            shift = 2.0 * math.pi * turns
            kink = abs(first[2] + shift - heading_end)
            if kink > tol_h:
                raise ValidationError(
                    f"segments[{index}]",
                    f"a start heading within {tol_h:g} rad of the end heading of segment "
                    f"{index - 1} ({math.degrees(end[2]):.4g} deg)",
                    f"{math.degrees(first[2]):.4g} deg, a kink of {math.degrees(kink):.4g} deg",
                    "The joint is not G1-continuous: insert an arc (Arc.from_tangent) between "
                    "the segments or fix their headings.",
                )
            offsets.append(offsets[-1] + before.length)
            shifts.append(shift)
        self.segments: tuple[Path, ...] = tuple(pieces)
        self._offsets = offsets
        self._shifts = shifts
        self.length = offsets[-1] + pieces[-1].length
        first = pieces[0]._local(0.0)
        last = pieces[-1]._local(pieces[-1].length)
        last_heading = last[2] + shifts[-1]
        gap = math.hypot(last[0] - first[0], last[1] - first[1])
        turns = round((last_heading - first[2]) / (2.0 * math.pi))
        kink = abs(last_heading - first[2] - 2.0 * math.pi * turns)
        closes = gap <= tol_p and kink <= tol_h and turns != 0
        if closed is None:
            self.closed = closes
        elif closed:
            if not closes:
                raise ValidationError(
                    "closed",
                    "a path whose end meets its start with the same heading",
                    f"an end {gap:.3g} m from the start with a kink of "
                    f"{math.degrees(kink):.4g} deg",
                )
            self.closed = True
        else:
            self.closed = False
        self._total_turn = 2.0 * math.pi * turns if self.closed else last_heading - first[2]

    @classmethod
    def build(cls, start: ArrayLike, heading: float,
              moves: Sequence[tuple[str, float] | tuple[str, float, float]],
              closed: bool | None = None) -> Composite:
        """Build a composite from moves, each continuing the previous one tangentially.

        Parameters
        ----------
        start
            First point (2,) [m].
        heading
            Initial heading [rad].
        moves
            ``("line", length)`` or ``("arc", radius, sweep)`` (sweep [rad], positive left).
        closed
            As for the constructor.

        Examples
        --------
        A 20 m x 10 m stadium:

        >>> import math
        >>> track = Composite.build((0, 0), 0.0, [("line", 20), ("arc", 5, math.pi),
        ...                                       ("line", 20), ("arc", 5, math.pi)])
        >>> track.closed
        True
        """
        point = as_finite_array("start", start, (2,))
        angle = as_finite_float("heading", heading)
        pieces: list[Path] = []
        for index, move in enumerate(moves):
            kind = move[0] if move else None
            if kind == "line" and len(move) == 2:
                piece: Path = Line.from_heading(point, angle, move[1])
            elif kind == "arc" and len(move) == 3:
                piece = Arc.from_tangent(point, angle, move[1], move[2])
            else:
                raise ValidationError(f"moves[{index}]",
                                      "('line', length) or ('arc', radius, sweep)", move)
            end = piece._local(piece.length)
            point = np.array(end[:2])
            angle = end[2]
            pieces.append(piece)
        return cls(pieces, closed=closed)

    @property
    def total_turn(self) -> float:
        """``theta_c(L) - theta_c(0)`` [rad]."""
        return self._total_turn

    def segment_at(self, s: float) -> int:
        """Index of the segment containing arc length ``0 <= s <= length``."""
        return max(bisect.bisect_right(self._offsets, s) - 1, 0)

    def _local(self, s: float) -> tuple[float, float, float, float, float]:
        index = self.segment_at(s)
        piece = self.segments[index]
        local = min(max(s - self._offsets[index], 0.0), piece.length)
        x, y, heading, kappa, dkappa = piece._local(local)
        return x, y, heading + self._shifts[index], kappa, dkappa

    def __repr__(self) -> str:
        return (f"Composite({len(self.segments)} segments, length={self.length:.6g} m, "
                f"closed={self.closed})")
