"""PNG pictures of a flight and its course scores (matplotlib, the optional `plot` extra).

`trajectory.png`: the track from above (north up) with the course's waypoints, and the
altitude over time, as the paper's Fig. 12; `scores.png`: the score of each waypoint with
a moving average over 20 waypoints and the mean, as Fig. 7 and 8. matplotlib's
object-oriented API with the Agg canvas: no pyplot, no global backend switch, no display.

Importing this module raises ImportError when matplotlib is absent; the command turns
that into one line.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.patches import Patch

from flyer.course.course import Course
from flyer.course.scoring import CourseScore, Outcome, score_track
from flyer.course.track import FlightTrack

TRAJECTORY_PNG = "trajectory.png"
SCORES_PNG = "scores.png"
MOVING_WINDOW = 20  # waypoints, as Fig. 7's curves
_COLOURS = {Outcome.PASSED: "tab:blue", Outcome.MISSED: "tab:red",
            Outcome.CRASHED: "black", Outcome.LOST: "tab:orange",
            Outcome.NOT_REACHED: "lightgrey"}


_ABOUT = {"HOME_POSITION": "home (HOME_POSITION)", "EKF origin": "the EKF origin",
          "first fix": "the first fix"}


def _save(fig: Figure, path: Path) -> Path:
    FigureCanvasAgg(fig)
    fig.savefig(path, dpi=110)
    return path


def plot_flight(track: FlightTrack, course: Course | None, folder: Path,
                title: str | None = None) -> list[Path]:
    """Write the pictures of this track (and its scores, with a course) into `folder`;
    `title` names the flight (default: the folder's name)."""
    score = score_track(course, track.samples) if course is not None else None
    written = [_save(trajectory_figure(track, course, score), folder / TRAJECTORY_PNG)]
    if score is not None:
        name = folder.name if title is None else title
        written.append(_save(scores_figure(score, title=name), folder / SCORES_PNG))
    return written


def trajectory_figure(track: FlightTrack, course: Course | None,
                      score: CourseScore | None) -> Figure:
    fig = Figure(figsize=(12, 5.2), layout="constrained")
    top, side = fig.subplots(1, 2, width_ratios=(1, 1.3))
    t = [s[0] for s in track.samples]
    north = [s[1] for s in track.samples]
    east = [s[2] for s in track.samples]
    alt = [s[3] for s in track.samples]
    top.plot(east, north, lw=0.9, color="tab:blue", label="track")
    top.plot(east[:1], north[:1], "o", color="tab:green", label="first sample")
    top.plot([0.0], [0.0], "^", color="black", label="home")
    if course is not None:
        wn = [w.north_m for w in course.waypoints]
        we = [w.east_m for w in course.waypoints]
        top.scatter(we, wn, s=22, facecolors="none", edgecolors="tab:grey", label="waypoints")
        for i, w in enumerate(course.waypoints):
            if i % 10 == 0:
                top.annotate(str(i), (w.east_m, w.north_m), fontsize=7, color="tab:grey",
                             xytext=(3, 3), textcoords="offset points")
    top.set_aspect("equal", adjustable="datalim")
    top.set_xlabel("east of home (m)")
    top.set_ylabel("north of home (m)")
    about = _ABOUT.get(track.reference, track.reference)
    top.set_title(f"from above ({track.source}, about {about})", fontsize=9)
    top.legend(fontsize=7, loc="best")
    top.grid(alpha=0.3)

    side.plot(t, alt, lw=0.9, color="tab:blue", label="altitude")
    if course is not None and score is not None:
        passed = [r for r in score.results if r.outcome is Outcome.PASSED]
        side.scatter([r.t_s for r in passed], [course.waypoints[r.index].alt_m for r in passed],
                     s=14, facecolors="none", edgecolors="tab:grey",
                     label="waypoint altitude, when passed")
    side.set_xlabel("time (s)")
    side.set_ylabel("altitude above home (m)")
    side.set_title(f"altitude, {track.duration_s:.0f} s", fontsize=9)
    side.legend(fontsize=7, loc="best")
    side.grid(alpha=0.3)
    return fig


def moving_average(values: list[float], window: int = MOVING_WINDOW) -> list[float]:
    """Trailing mean over up to `window` values (shorter at the start)."""
    out, total = [], 0.0
    for i, v in enumerate(values):
        total += v
        if i >= window:
            total -= values[i - window]
        out.append(total / min(i + 1, window))
    return out


def scores_figure(score: CourseScore, title: str = "") -> Figure:
    fig = Figure(figsize=(10, 4), layout="constrained")
    ax = fig.subplots()
    idx = [r.index for r in score.results]
    ax.bar(idx, score.scores_pct, color=[_COLOURS[r.outcome] for r in score.results],
           width=0.8)
    ax.plot(idx, moving_average(score.scores_pct), color="tab:purple", lw=1.5,
            label=f"mean of the last {MOVING_WINDOW}")
    ax.axhline(score.mean_pct, color="black", lw=0.8, ls="--",
               label=f"mean {score.mean_pct:.1f} % (SD {score.sd_pct:.1f})")
    # one patch per outcome in its bars' colour (an empty ax.bar() ignores its colour)
    handles = ax.get_legend_handles_labels()[0]
    for outcome in Outcome:
        n = score.count(outcome)
        if n:
            handles.append(Patch(facecolor=_COLOURS[outcome], label=f"{outcome.value} ({n})"))
    ax.set_ylim(0, 105)
    ax.set_xlabel("waypoint")
    ax.set_ylabel("score (%)")
    ax.set_title(f"score per waypoint {title}".strip(), fontsize=9)
    ax.legend(handles=handles, fontsize=7, loc="lower left")
    ax.grid(alpha=0.3, axis="y")
    return fig
