"""The figures of one Ch. 2 plan (``labkit plan --out DIR``): phase plane (Fig. 2.1/2.4 d-f),
stroboscopic view (Fig. 2.4 a-c), normalized joint velocities and torques against s and against t
(Fig. 2.5/2.14), each titled with the method's label, the robot, the task and (for a method that
weighs with Q_γ) the reading of (2.17) it used. Drawing is :mod:`labkit.figures.ch2`'s."""
from __future__ import annotations

from pathlib import Path

from labkit.errors import UnknownNameError
from labkit.figures import labels

#: the figures a plan can write, by the names ``--figures`` takes
FIGURES = ("phase", "strobe", "normalized-s", "normalized-t")


def stem(r) -> str:
    """A plan's figures' stem: robot, task, method, distinguishing parameters ('planar3r_line_pgv_delta5')."""
    return labels.stem(r.robot.name, r.task, labels.tag(r.method_record, r.params))


def tag(r) -> str:
    """"PGV $\\delta$ = 5 on planar3r 'line'": what every title of the plan says (mathtext)."""
    return f"{labels.title(r.method_record, r.params)} on {r.robot.name} '{r.task}'"


def write_figures(r, out, which=FIGURES) -> list:
    """PNG figures of a PlanResult into folder ``out``; returns the paths written (also appended to ``r.figures``)."""
    from labkit.ch2.plan import path_samples
    from labkit.figures import ch2 as plots

    out = Path(out)
    name, title = stem(r), tag(r)
    files = []
    for w in which:
        if w not in FIGURES:
            raise UnknownNameError("figure", w, FIGURES)
        if w == "phase":
            files.append(plots.save_phase_plane(
                r.topp, out / f"{name}_phase.png", title=f"Phase plane, {title} (cf. thesis Fig. 2.1/2.4)"))
        elif w == "strobe":
            files.append(plots.save_strobe(
                r.robot, r.jpath.q, out / f"{name}_strobe.png", path_xyz=path_samples(r.path),
                title=f"Stroboscopic view, {title} (cf. thesis Fig. 2.4)"))
        else:
            against = w.split("-")[1]
            files.append(plots.save_normalized(
                r.topp, r.robot, out / f"{name}_normalized_{against}.png", against=against,
                tau_scale=r.tau_scale, qd_scale=r.qd_scale if r.velocity_limits else 0.0,
                title=f"Normalized joint velocities and torques vs {against}, {title} "
                      f"(cf. thesis Fig. 2.5/2.14)"))
    r.figures.extend(files)
    return files


def write_comparison(results, path, title: str):
    """One phase plane with each plan's optimal profile ṡ*(s) in its method's colour (cf. Fig. 2.4 d-f, 2.8 e-h)."""
    from labkit.figures import ch2 as plots

    return plots.save_profiles([(r.method_record, r) for r in results], path, title=title)
