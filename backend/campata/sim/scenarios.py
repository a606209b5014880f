"""The simulator's scenarios: where the session happens, how long, and which field conditions it
exercises. Names are stable: the registration benchmark iterates over :data:`SCENARIOS`.

>>> sorted(SCENARIOS)[:3]
['antimeridian-high-latitude', 'latency-0.18', 'latency-0.5-jitter']
>>> SCENARIOS['viaduct'].deck_interval(420.0)
(120.0, 270.0)
"""

from __future__ import annotations

from dataclasses import dataclass, field


class UnknownScenarioError(KeyError):
    """No scenario has that name."""


class ScenarioDurationError(ValueError):
    """The requested duration is too short for the scenario's schedule."""


@dataclass(frozen=True)
class Site:
    """A site: the local ENU origin on the ground, and the geoid undulation used there."""

    name: str
    lat_deg: float
    lon_deg: float
    ground_alt_m: float
    """Ground height above mean sea level at the origin, metres."""
    geoid_undulation_m: float
    """N = h_ellipsoid - H_msl, metres: a stated constant, not interpolated from a geoid grid."""
    undulation_source: str


VOLTO_SANTO = Site(
    name="Volto Santo viaduct, Naples",
    lat_deg=40.86919,
    lon_deg=14.25741,
    # The paper's Table 2 logs altMSL 103.7-110.1 m for the head-worn receiver along the route.
    ground_alt_m=102.5,
    geoid_undulation_m=46.0,
    undulation_source="assumed constant, about the EGM2008 value for Naples (45-47 m)",
)

ANTIMERIDIAN = Site(
    name="Chukotka coast, antimeridian",
    lat_deg=65.7,
    lon_deg=179.9995,
    ground_alt_m=12.0,
    geoid_undulation_m=10.0,
    undulation_source="assumed constant (order of magnitude of EGM2008 there)",
)


@dataclass(frozen=True)
class Scenario:
    """One field condition. Times are seconds on the device clock from the session start."""

    name: str
    description: str
    site: Site = VOLTO_SANTO
    duration_s: float = 360.0
    min_duration_s: float = 60.0
    rtk_hz: int = 1
    latency_s: float = 0.18
    """Mean RTK-to-VIO latency: fix arrival = GNSS epoch + latency (the paper's Delta T = 0.18 s)."""
    latency_jitter: tuple[str, float] = ("uniform", 0.010)
    """('uniform', half-width s) | ('normal', sd s) | ('none', 0): jitter of each fix's latency."""
    standing: tuple[tuple[float, float], ...] = ()
    """Intervals of standing still (besides the natural stops of a walk)."""
    deck: bool = False
    """Walk under a low deck: RTK degrades to float/single in :meth:`deck_interval`."""
    multipath: bool = False
    """Bursts of fixes that report RTK-fixed accuracy but are off by 0.5-2 m."""
    resets: bool = False
    """Occasional VIO tracking losses followed by a reference-space reset."""
    reset_transform: bool = False
    """The reset records carry the runtime's transform between the old and the new space (WebXR
    reports it when the runtime knows it; without it the page must bridge the reset itself)."""
    draws_from: str | None = None
    """Take the random draws of this scenario instead of its own: the same sessions, differing only
    in what this scenario reports differently."""
    course_deg: float | None = None
    """Mean walking direction (azimuth) the route keeps to, or None for a free route."""
    start_enu_m: tuple[float, float] | None = None
    """Start point in the site's ENU frame, or None for a random point within 20 m."""
    tags: tuple[str, ...] = field(default=())

    def deck_interval(self, duration_s: float) -> tuple[float, float] | None:
        """Under-deck interval: open area for 120 s, under the deck until 150 s before the end."""
        if not self.deck:
            return None
        return (120.0, duration_s - 150.0)


_SCENARIOS = [
    Scenario("open-sky", "RTK fixed throughout (hAcc 14-25 mm), walking a route with turns and natural stops."),
    Scenario(
        "viaduct",
        "Volto Santo viaduct: open area (RTK fixed), then under the low deck (float/single, hAcc 0.3-8 m, "
        "Table 3 statistics), then back out to RTK fixed after re-convergence.",
        duration_s=420.0, min_duration_s=360.0, deck=True,
    ),
    Scenario(
        "multipath",
        "RTK fixed, with bursts of wrongly fixed solutions: hAcc still 14-25 mm but the position is off by 0.5-2 m.",
        multipath=True,
    ),
    Scenario(
        "standing",
        "Walk 30 s, stand still for 3 minutes looking around, then walk again.",
        duration_s=390.0, min_duration_s=300.0, standing=((33.0, 213.0),),
    ),
    Scenario(
        "latency-0.18",
        "Open sky with exactly the paper's constant latency of 0.18 s (no jitter).",
        latency_jitter=("none", 0.0),
    ),
    Scenario(
        "latency-0.5-jitter",
        "Open sky with 0.5 s latency and 50 ms (1 sigma) jitter, arrival order preserved.",
        latency_s=0.5, latency_jitter=("normal", 0.050),
    ),
    Scenario(
        "tracking-reset",
        "Open sky with VIO tracking lost for 0.5 s every 50-110 s, then a reference-space reset (new origin and yaw).",
        resets=True,
    ),
    Scenario(
        "tracking-reset-transform",
        "The tracking-reset sessions, with the runtime reporting each reset's transform (as a runtime that "
        "relocalises in its old map does): what resets cost once the bridge is given.",
        resets=True, reset_transform=True, draws_from="tracking-reset",
    ),
    Scenario(
        "antimeridian-high-latitude",
        "65.7 N next to the antimeridian: the route starts 30 m west of it and walks east across it.",
        site=ANTIMERIDIAN, course_deg=90.0, start_enu_m=(-30.0, 0.0), min_duration_s=240.0,
    ),
    Scenario("open-sky-5hz", "Open sky with the receiver at 5 Hz.", rtk_hz=5),
]

SCENARIOS: dict[str, Scenario] = {s.name: s for s in _SCENARIOS}


def get_scenario(name: str) -> Scenario:
    """The scenario called ``name``; :class:`UnknownScenarioError` listing the known names otherwise."""
    try:
        return SCENARIOS[name]
    except KeyError:
        raise UnknownScenarioError(
            f"unknown scenario {name!r}; known: {', '.join(SCENARIOS)}"
        ) from None
