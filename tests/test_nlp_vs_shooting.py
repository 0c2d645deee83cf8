"""Cross-check of the CasADi/Ipopt NLP against the independent shooting baseline.

:mod:`elastica_nlp.mechanics.shooting` solves the same equilibrium (Liu & Chen 2012, Section 3) by the
paper's own method, DOP853 at rtol 1e-12 and scipy Newton, sharing nothing with the NLP but the
input classes. Every state here is first reached by the NLP through continuation (the path
drivers or the stepper), then re-solved by shooting with the same contact, wall, wall and clamp
modes, control, input and references ``r.reference``. Newton starts from the NLP values
perturbed by 1e-3 relative plus 1e-4 absolute, so agreement to 1e-6 is not inherited from the
starting point.

Tolerances. The NLP integrates with fixed-step RK4 (order 4 in the step,
tests/test_convergence.py); the stepper refines the grid only when the independent
re-integration of the trajectory disagrees beyond verify_tol = 1e-6, and the error of the
unknowns can be a few times larger than that trajectory residual (at the default
Discretisation(24, 3): 3.2e-6 in P_B and 1.4e-6 in T_C for the rolling inner-wall line
contact at F_A = -10, 7e-6 in F_A at F_A = -14). Hence three levels:

* a parametrised state re-solved by the NLP at :data:`FINE` = Discretisation(64, 4), RK4
  error ~160x below the default grid, must agree to 1e-6 *absolute* in every unknown;
* the state at the grid it was computed with must agree to 1e-6 * max(1, |x|)
  (:data:`TOL_OWN_GRID`: catches a wrong branch, mode or reference, not the RK4 error);
* points of the Fig. 5 and sinusoid paths (issue 3) must agree to 1e-6 * max(1, |x|) at the
  grid they were computed with.

"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from elastica_nlp import (
    CircularChannel,
    Control,
    Discretisation,
    Friction,
    Stepper,
    StepperState,
    solve_equilibrium,
)
from elastica_nlp.mechanics.shooting import VALUE_KEYS

FINE = Discretisation(nodes=64, substeps=4)
TOL = 1e-6
#: Agreement of a state at the discretisation it was computed with (scaled, see above).
TOL_OWN_GRID = 1e-6
#: Smallest R_C at which the point-contact friction ratio mu = T_C / R_C is compared.
MU_R_MIN = 1e-2
#: Relative and absolute perturbation of the shooting start.
PERTURB_REL, PERTURB_ABS = 1e-3, 1e-4
#: Every K-th point of a path (plus all event points) is re-solved in the path tests.
K = 3

# -- stepper continuations on other geometries (psi [deg], eta, mu_wall, control, targets) -----
SEQUENCES: dict[str, tuple[float, float, float, str, tuple[float, ...]]] = {
    "psi165-eta0.8-mu0.5-force": (165.0, 0.8, 0.5, "force", (1.0, 3.0, 2.0, 0.0, -1.0, -4.0, -3.0)),
    "psi165-eta0.8-mu0.5-disp": (165.0, 0.8, 0.5, "displacement", (0.1, 0.2)),
    "psi165-eta0.8-mu0-disp": (165.0, 0.8, 0.0, "displacement", (0.1, 0.2)),
    "psi120-eta0.7-mu0.5-force": (120.0, 0.7, 0.5, "force", (1.0, 3.0, 2.0)),
    "psi120-eta0.7-mu0-disp": (120.0, 0.7, 0.0, "displacement", (0.1, 0.2)),
}


@dataclass(frozen=True)
class Case:
    """One NLP state to cross-check.

    The state is the one on ``source`` (a :class:`PaperPaths` name or a key of
    :data:`SEQUENCES`) at input ``at`` with the given contact, wall, control and modes. A
    *derived* case (``delta`` given) starts from the source state with modes ``src_mode`` /
    ``src_clamp`` and re-solves it at input ``x + delta`` in ``control`` (x = F_A or dl_A of
    the source state) with the source's slip and dl_B as references and the friction modes
    left to the NLP's complementarity decision; ``wall_mode`` / ``clamp_mode`` are then the
    modes expected from that decision (e.g. rolling after a reversal).
    """

    source: str
    at: float
    contact: str
    wall: str | None
    control: str
    wall_mode: str | None
    clamp_mode: str = "stick"
    delta: float | None = None
    src_mode: str | None = None
    src_clamp: str | None = None

    @property
    def mu(self) -> float:
        if self.source in SEQUENCES:
            return SEQUENCES[self.source][2]
        return float(self.source.rsplit("-mu", 1)[1])  # paper path names end in -mu<mu_wall>

    @property
    def src_control(self) -> str:
        if self.source in SEQUENCES:
            return SEQUENCES[self.source][3]
        return "displacement" if self.source.startswith("sin") else "force"

    @property
    def id(self) -> str:
        parts = [self.contact]
        if self.contact != "none":
            parts += [self.wall, self.control, self.wall_mode]
        else:
            parts += [self.control]
        if self.control == "displacement":
            parts.append({"stick": "Bstuck", "slip+": "Bslip_out", "slip-": "Bslip_in"}[self.clamp_mode])
        sym = "F" if self.src_control == "force" else "dl"
        val = f"{self.at:.2f}" if sym == "F" else f"{self.at:.5f}"
        if self.delta is None:
            parts.append(f"{sym}{val}")
        elif self.src_control == self.control:
            parts.append(f"{sym}{val}{self.delta:+g}")
        else:
            parts.append(f"dl({sym}{val}){self.delta:+g}")
        if self.source in SEQUENCES:
            psi, eta, mu, _, _ = SEQUENCES[self.source]
            parts.append(f"mu{mu:g}-psi{psi:g}-eta{eta:g}")
        else:
            parts.append(f"mu{self.mu:g}")
        return "-".join(parts)


def _c(source, at, contact, wall, control, wall_mode, clamp_mode="stick", **kw) -> Case:
    return Case(source, at, contact, wall, control, wall_mode, clamp_mode, **kw)


F, D = "force", "displacement"
CASES: list[Case] = [
    # ---- free rod -------------------------------------------------------------------------
    _c("push-mu0", 0.1, "none", None, F, None),
    _c("fig5-push-mu0.5", 0.2, "none", None, F, None),
    _c("psi120-eta0.7-mu0.5-force", 1.0, "none", None, F, None),
    _c("sin-mu0", 0.07765, "none", None, D, None),
    _c("sin-mu0", -0.21213, "none", None, D, None),  # after B slipped in: dl_B = -0.136
    _c("sin-mu0.5", 0.25981, "none", None, D, None),  # after B slipped out: dl_B = +0.126
    _c("sin-mu0.5", -0.11481, "none", None, D, None),
    _c("psi165-eta0.8-mu0-disp", 0.1, "none", None, D, None),
    # ---- point contact, outer wall, force control ----------------------------------------------
    _c("push-mu0", 0.5, "point", "outer", F, "slide"),
    _c("push-mu0", 1.1, "point", "outer", F, "slide"),
    _c("fig5-push-mu0.5", 0.5, "point", "outer", F, "slide+"),
    _c("fig5-push-mu0.5", 1.2, "point", "outer", F, "roll"),
    _c("fig5-push-mu0.5", 0.5, "point", "outer", F, "slide-"),
    _c("psi165-eta0.8-mu0.5-force", 1.0, "point", "outer", F, "slide+"),
    _c("psi120-eta0.7-mu0.5-force", 3.0, "point", "outer", F, "slide+"),
    _c("psi120-eta0.7-mu0.5-force", 2.0, "point", "outer", F, "roll"),
    # ---- point contact, outer wall, displacement control -----------------------------------
    _c("sin-mu0", 0.15, "point", "outer", D, "slide"),
    _c("sin-mu0", 0.28978, "point", "outer", D, "slide"),
    _c("sin-mu0.5", 0.15, "point", "outer", D, "slide+"),
    _c("sin-mu0.5", 0.27716, "point", "outer", D, "slide-"),
    _c("sin-mu0.5", 0.15, "point", "outer", D, "roll", delta=-1e-3, src_mode="slide+"),
    _c("fig5-push-mu0.5", 1.2, "point", "outer", D, "roll", delta=-1e-3, src_mode="roll"),
    _c("psi120-eta0.7-mu0-disp", 0.2, "point", "outer", D, "slide", "slip+"),
    # ---- point contact, inner wall, force control -----------------------------------------------
    _c("pull-mu0", -1.0, "point", "inner", F, "slide"),
    _c("pull-mu0", -1.5, "point", "inner", F, "slide"),
    _c("pull-mu0.5", -2.0, "point", "inner", F, "slide-"),
    _c("pull-mu0.5", -1.0, "point", "inner", F, "slide+"),
    _c("pull-mu0.5", -2.0, "point", "inner", F, "roll", delta=0.1, src_mode="slide-"),
    _c("psi165-eta0.8-mu0.5-force", -1.0, "point", "inner", F, "slide-"),
    # ---- point contact, inner wall, displacement control -----------------------------------
    _c("sin-mu0", -0.27716, "point", "inner", D, "slide"),
    _c("sin-mu0", 0.0, "point", "inner", D, "slide"),
    _c("sin-mu0.5", -0.27716, "point", "inner", D, "slide+"),
    _c("pull-mu0.5", -2.0, "point", "inner", D, "slide-", delta=-1e-3, src_mode="slide-"),
    _c("pull-mu0.5", -2.0, "point", "inner", D, "roll", delta=1e-3, src_mode="slide-"),
    # ---- line contact, outer wall, force control --------------------------------------------
    _c("push-mu0", 1.7, "line", "outer", F, "slide"),
    _c("push-mu0", 1.76975, "line", "outer", F, "slide"),  # at F_max, B about to slip
    _c("fig5-push-mu0.5", 3.0, "line", "outer", F, "slide+"),
    _c("fig5-push-mu0.5", 3.0, "line", "outer", F, "roll"),
    _c("fig5-push-mu0.5", 2.0, "line", "outer", F, "roll"),
    _c("psi165-eta0.8-mu0.5-force", 3.0, "line", "outer", F, "slide+"),
    _c("psi165-eta0.8-mu0.5-force", 2.0, "line", "outer", F, "roll"),
    # ---- line contact, outer wall, displacement control (B stuck and slipping out) ----------
    _c("sin-mu0", 0.25981, "line", "outer", D, "slide", "slip+"),
    _c("sin-mu0.5", 0.21213, "line", "outer", D, "slide+", "slip+"),
    _c("sin-mu0.5", 0.29743, "line", "outer", D, "roll"),  # just after the reversal
    _c("sin-mu0.5", 0.21213, "line", "outer", D, "roll", delta=-2e-3, src_mode="slide+", src_clamp="slip+"),
    _c("fig5-push-mu0.5", 3.0, "line", "outer", D, "roll", delta=-1e-3, src_mode="roll"),
    _c("psi165-eta0.8-mu0.5-disp", 0.2, "line", "outer", D, "slide+"),
    _c("psi165-eta0.8-mu0-disp", 0.2, "line", "outer", D, "slide", "slip+"),
    # ---- line contact, inner wall, force control --------------------------------------------
    _c("pull-mu0", -5.0, "line", "inner", F, "slide"),
    _c("pull-mu0", -4.0, "line", "inner", F, "slide"),
    _c("pull-mu0.5", -10.0, "line", "inner", F, "slide-"),
    _c("pull-mu0.5", -10.0, "line", "inner", F, "roll"),
    _c("pull-mu0.5", -3.5, "line", "inner", F, "slide+"),
    _c("psi165-eta0.8-mu0.5-force", -4.0, "line", "inner", F, "slide-"),
    _c("psi165-eta0.8-mu0.5-force", -3.0, "line", "inner", F, "roll"),
    # ---- line contact, inner wall, displacement control (B stuck and slipping in) -----------
    _c("sin-mu0", -0.11481, "line", "inner", D, "slide", "slip-"),
    _c("sin-mu0", -0.29743, "line", "inner", D, "slide"),
    _c("sin-mu0.5", -0.03916, "line", "inner", D, "slide-"),
    _c("sin-mu0.5", -0.15, "line", "inner", D, "slide-", "slip-"),
    _c("sin-mu0.5", -0.29743, "line", "inner", D, "roll"),  # just after the reversal
    _c("sin-mu0.5", -0.28978, "line", "inner", D, "slide+"),
    _c("sin-mu0.5", -0.07765, "line", "inner", D, "roll", delta=2e-3, src_mode="slide-", src_clamp="slip-"),
    _c("pull-mu0.5", -10.0, "line", "inner", D, "roll", delta=1e-3, src_mode="roll"),
]


# -- helpers ------------------------------------------------------------------------------------
def _mode(m) -> str | None:
    return None if m is None else m.value


def _wall(r) -> str | None:
    return None if r.pattern.wall is None else r.pattern.wall.value


def _describe(r) -> str:
    return f"{r.control.value} {r.value:+.6g}: {r.label}"


def perturbed(values: dict[str, float]) -> dict[str, float]:
    """Shooting start: the NLP values moved by 1e-3 relative + 1e-4 absolute."""
    return {
        k: values[k] * (1 + PERTURB_REL) + PERTURB_ABS
        for k in VALUE_KEYS
        if math.isfinite(values.get(k, math.nan))
    }


def disagreement(r, sol_values: dict[str, float]) -> dict[str, tuple[float, float]]:
    """Per unknown: (|NLP - shooting|, scale max(1, |shooting|)); inf if only one is defined.

    Also compares the NLP's accumulated slip S with S = dl_A - s_C - rho theta_C from the
    shooting values (docs/model.md).
    """
    out: dict[str, tuple[float, float]] = {}
    v = r.values
    for k in VALUE_KEYS:
        a, b = v[k], sol_values[k]
        if k == "mu" and r.pattern.contact.value == "point" and not abs(sol_values["R_C"]) >= MU_R_MIN:
            continue
        if math.isnan(a) and math.isnan(b):
            continue
        err = abs(a - b) if math.isfinite(a) and math.isfinite(b) else math.inf
        out[k] = (err, max(1.0, abs(b)) if math.isfinite(b) else 1.0)
    if r.pattern.contact.value != "none":
        rho = r.channel.radius(r.pattern.wall)
        s = sol_values["dl_A"] - sol_values["s_C"] - rho * sol_values["theta_C"]
        out["S"] = (abs(v["S"] - s), max(1.0, abs(s)))
    return out


def worst(d: dict[str, tuple[float, float]], scaled: bool) -> tuple[str, float]:
    """Key and value of the largest (scaled or absolute) disagreement."""
    key = max(d, key=lambda k: d[k][0] / (d[k][1] if scaled else 1.0))
    return key, d[key][0] / (d[key][1] if scaled else 1.0)


def _table(d: dict[str, tuple[float, float]]) -> str:
    return ", ".join(f"{k}={e:.2e}" for k, (e, _) in sorted(d.items(), key=lambda kv: -kv[1][0]))


def _mode_is(actual: str | None, expected: str | None) -> bool:
    """Wall-mode match; "slide" (used for mu_wall = 0, where the direction has no effect)
    matches either sliding direction."""
    return actual == expected or (expected == "slide" and actual in ("slide+", "slide-"))


def _matches(r, contact, wall, wall_mode, clamp_mode) -> bool:
    return (
        r.pattern.contact.value == contact
        and _wall(r) == wall
        and (contact == "none" or _mode_is(_mode(r.wall_mode), wall_mode))
        and (clamp_mode is None or r.clamp_mode.value == clamp_mode)
    )


# -- fixtures -----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def sources(paper_paths):
    """``sources(name)``: the list of StepResults of a paper path or a stepper sequence."""
    cache: dict[str, list] = {}

    def get(name: str) -> list:
        if name not in cache:
            if name in SEQUENCES:
                psi, eta, mu, control, targets = SEQUENCES[name]
                st = Stepper(CircularChannel.from_degrees(psi, eta), Friction(mu, 1.0), control=control)
                state = st.init(0.0)
                results = [state.result]
                for target in targets:
                    out = st.step(state, target)
                    assert not out.stopped, f"{name}: clamp B slipped before input {target}"
                    results += out.results
                    state = out.state
                cache[name] = results
            else:
                cache[name] = paper_paths(name).results
        return cache[name]

    return get


@pytest.fixture(scope="module")
def nlp_state(sources):
    """``nlp_state(case)``: the NLP StepResult a :class:`Case` describes."""

    def get(case: Case):
        results = sources(case.source)
        derived = case.delta is not None
        want = (
            (case.src_mode, case.src_clamp or ("stick" if case.src_control == "force" else None))
            if derived
            else (case.wall_mode, case.clamp_mode)
        )
        hits = [
            r
            for r in results
            if abs(r.value - case.at) <= 1e-5 and _matches(r, case.contact, case.wall, *want)
        ]
        if not hits:
            near = [_describe(r) for r in results if abs(r.value - case.at) <= 0.05]
            pytest.fail(f"no state {case.id} on {case.source}; states near {case.at}: {near}")
        r = hits[0]
        if not derived:
            return r
        control = Control(case.control)
        x = r.values["F_A" if control is Control.FORCE else "dl_A"]
        ref = StepperState(r).reference  # the slip and dl_B of the source state
        return solve_equilibrium(
            r.channel,
            r.friction,
            pattern=r.pattern,
            control=control,
            value=x + case.delta,
            reference=ref,
            wall_mode=None,
            clamp_mode=None,
            guess=r,
            discretisation=r.discretisation,
        )

    return get


# -- tests --------------------------------------------------------------------------------------
def test_cases_cover_every_pattern_wall_and_control() -> None:
    """At least 3 states for every (pattern, wall, control), rolling and sliding for each
    contact, both wall friction coefficients on the paper channel, B slipping in displacement
    control for both line contacts, and states on other geometries."""
    combos: dict[tuple, list[Case]] = {}
    for c in CASES:
        combos.setdefault((c.contact, c.wall, c.control), []).append(c)
    expected = [("none", None, F), ("none", None, D)] + [
        (p, w, ctl) for p in ("point", "line") for w in ("outer", "inner") for ctl in (F, D)
    ]
    assert sorted(combos, key=str) == sorted(expected, key=str)
    for key, cs in combos.items():
        assert len(cs) >= 3, key
        paper = [c for c in cs if c.source not in SEQUENCES]
        assert {c.mu for c in paper} == {0.0, 0.5}, key
        if key[0] != "none":
            modes = {c.wall_mode for c in cs}
            assert "roll" in modes and modes & {"slide", "slide+", "slide-"}, key
    for wall, slip in (("outer", "slip+"), ("inner", "slip-")):
        assert any(c.clamp_mode == slip for c in combos[("line", wall, D)])
    assert len({c.source for c in CASES if c.source in SEQUENCES}) >= 2
    assert len({c.id for c in CASES}) == len(CASES)


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_nlp_state_matches_shooting(case: Case, nlp_state, shoot_like) -> None:
    """Shooting, started away from the NLP state, converges to it: to 1e-6 absolute against
    the NLP re-solved at :data:`FINE`, and to 1e-6 (relative above 1) against the state at
    the grid it was computed with."""
    r = nlp_state(case)
    assert r.success, r.message
    assert (r.pattern.contact.value, _wall(r), r.control.value) == (case.contact, case.wall, case.control)
    assert _mode_is(_mode(r.wall_mode), case.wall_mode), _describe(r)
    assert r.clamp_mode.value == case.clamp_mode, _describe(r)

    start = perturbed(r.values)
    sol = shoot_like(r, start)
    assert sol.success, f"shooting did not converge from the perturbed NLP state: {sol.message}"
    d = disagreement(r, sol.values)
    key, err = worst(d, scaled=True)
    assert err <= TOL_OWN_GRID, f"{r.discretisation}: {key} differs by {err:.2e} (scaled); {_table(d)}"

    fine = r.solve_again(guess=r, discretisation=FINE)
    d_fine = disagreement(fine, sol.values)
    key, err = worst(d_fine, scaled=False)
    assert err <= TOL, f"{FINE}: {key} differs by {err:.2e}; {_table(d_fine)}"


PATH_NAMES = ["fig5-push-mu0.5", "sin-mu0.5", "sin-mu0"]


@pytest.mark.parametrize("name", PATH_NAMES)
def test_path_points_agree_with_shooting(name: str, paper_paths, shoot_like) -> None:
    """Issue 3: points of a computed path, re-solved by the shooting baseline (same modes,
    same references), agree. Every K-th point and every located event point, each at the grid
    it was computed with, to 1e-6 * max(1, |x|)."""
    path = paper_paths(name)
    events = {id(e.result) for e in path.events}
    picked = [(i, r) for i, r in enumerate(path.results) if i % K == 0 or id(r) in events]
    assert len(picked) >= 15
    failures = []
    for i, r in picked:
        sol = shoot_like(r, perturbed(r.values))
        if not sol.success:
            failures.append(f"#{i} {_describe(r)}: shooting failed: {sol.message}")
            continue
        d = disagreement(r, sol.values)
        key, err = worst(d, scaled=True)
        if err > TOL:
            failures.append(f"#{i} {_describe(r)}: {key} differs by {err:.2e}; {_table(d)}")
    assert not failures, "\n".join(failures)
