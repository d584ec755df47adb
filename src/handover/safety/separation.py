"""Speed and separation monitoring next to the person, with the hand-off to contact at the palm.

:class:`SeparationMonitor` judges, at every motion tick, the arm at joints ``q`` moving at
``dq`` against the person's latest geometry (:class:`PersonGeometry`, in panda_link0), and
returns a :class:`Verdict`: the zone and the tool speed limit the motion side must keep.

Per capsule i of the arm (:class:`ArmGeometry`): d_i its surface distance to the nearest
sphere of the person (whose radii already include the sensing uncertainty Z_d), v_r,i the speed
of its nearest point toward that sphere (floored at 0), v_h,i the hand's measured velocity
projected on the same line toward the capsule (floored at 0), S_s,i how much d_i can shrink
while the arm brakes from its joint speeds (:meth:`ArmGeometry.measure`). :func:`protective_separation` gives S_p for
those. The zones, from the least to the most restrictive:

- FREE (no limit: the profile's own): every capsule farther than S_p(human_speed, v_r,i), ISO
  13855's default 1.6 m/s for a hand whose speed is not relied on.
- REDUCED (the tool at ``reduced_speed``, ISO 10218-1's 250 mm/s): some capsule is nearer than
  that: the handover zone. From here S_p is computed with the hand's MEASURED speed v_h,i. Also
  before any person is seen: the arm only ever reaches for a hand, and a target can come before
  the geometry of the same hand does (a subscription connecting late at start-up), so full
  speed needs a person seen far away, not one not yet seen. Likewise once the hand has not been
  seen for ``forget_after`` (below).
- CONTACT (the tool at min(reduced_speed, the permitted contact speed)): a gripper capsule
  (hand, fingers) is within ``contact_distance`` of the person. Power and force limiting governs
  the last centimetres: the permitted contact speed is :func:`permitted_contact_speed` for the
  larger of the Panda's effective mass toward the hand (with the object) and ISO's M/2 + m_L.
  Separation below S_p is a stop reason here only for a capsule closing in on the hand faster
  than the permitted contact speed (the hand's and the capsule's speeds toward each other added):
  slower contact is within PFL, and the gripper reaching the palm at the tool's limit is the
  intended contact, so the gripper's own separation stops the arm only when the hand rushes at
  it. The clearance still holds for every link but the gripper.
- STOP (tool_speed_limit 0: a protective stop, braking within the limits): a capsule subject to
  the separation rule is nearer than S_p (e.g. the hand lunges at a moving arm), or any capsule
  but the gripper's is nearer the hand than ``clearance``.

A stricter zone takes effect at once; a laxer one only after the stricter zone's reasons have
been clear for ``resume_after`` s (hysteresis on the time passed in). A joint state, a time or a
person's geometry that is not finite is a stop.

An old geometry (the arm covers the hand from the camera for seconds): a geometry older than
``stale_after`` is held where it was last seen, every sphere grown by ``stale_margin`` + (the
last measured hand speed - ``stale_speed_floor``, at least 0) x its age, at most
``max_growth``. A hand that rested when it was last seen (its measured speed no more than the
noise floor) stays where it was, and the arm goes on reaching it; one that was moving claims
the space it could have reached. This relies on the camera's view: a hand that starts moving
while unseen, or gets farther than ``max_growth``, is not covered. A geometry older than
``forget_after`` is dropped, and the arm moves on at the reduced speed, below the permitted
contact speed: held for good, the grown hand of a person who moved on while the arm hid them
from the camera kept the arm stopped where it still hid them, until they came back into view.

``Verdict.separation`` is the smallest d_i over the capsules (but the gripper's in CONTACT,
whose nearness is intended), the stopping capsule's when stopping; ``nearest``
names that capsule's link; ``s_p`` is the S_p it is held to: with the default human speed in
FREE, with the measured one otherwise.
"""

from __future__ import annotations

import dataclasses
import enum

import numpy as np

from handover.config import SafetyConfig, SeparationConfig
from handover.safety.arm import ArmGeometry
from handover.safety.contact import effective_mass, iso_effective_mass, permitted_contact_speed
from handover.safety.person import PersonGeometry


class Zone(enum.StrEnum):
    FREE = "free"
    REDUCED = "reduced"
    CONTACT = "contact"
    STOP = "stop"


_RANK = {Zone.FREE: 0, Zone.REDUCED: 1, Zone.CONTACT: 2, Zone.STOP: 3}


@dataclasses.dataclass(frozen=True)
class Verdict:
    """One update's judgement (the module docstring defines each field)."""

    zone: Zone
    separation: float  # [m]
    s_p: float  # [m]
    tool_speed_limit: float | None  # [m/s] None: the profile's own limits; 0: stop
    nearest: str  # link name, "" without a person
    reason: str  # one readable line


def protective_separation(v_h: float, v_r: float, cfg: SeparationConfig, stop_distance: float | None = None) -> float:
    """[m] ISO/TS 15066's S_p = v_h (T_r + T_s) + v_r T_r + S_s + C + Z_r for a human speed
    ``v_h`` and a robot approach speed ``v_r`` [m/s] (element-wise on arrays too).

    S_s is ``stop_distance`` [m], the robot's stopping distance (the monitor passes each
    capsule's bound, :meth:`ArmGeometry.measure`); without it v_r T_s / 2, braking at a
    constant rate along the line. Z_d is not added here: it is in the person's sphere radii, so
    the distances compared with S_p are already short by it.
    """
    t_r, t_s = cfg.reaction_time, cfg.stop_time
    s_s = v_r * t_s / 2.0 if stop_distance is None else stop_distance
    return v_h * (t_r + t_s) + v_r * t_r + s_s + cfg.intrusion + cfg.robot_uncertainty


class SeparationMonitor:
    """The zone and tool speed limit at every tick; keeps the hysteresis between ticks."""

    def __init__(self, cfg: SafetyConfig, arm: ArmGeometry):
        self.cfg, self.arm = cfg, arm
        self._iso_mass = iso_effective_mass(arm.robot, cfg.contact.object_mass)
        self._held = Zone.FREE
        self._since: float | None = None  # when the held zone's reasons were last seen clear

    def update(self, q: np.ndarray, dq: np.ndarray, person: PersonGeometry | None, now: float) -> Verdict:
        """The verdict for the arm at ``q`` [rad] moving at ``dq`` [rad/s] at ``now`` [s] against
        ``person`` in panda_link0 (None: no person seen yet, the reduced zone)."""
        s, c = self.cfg.separation, self.cfg.contact
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq)) and np.isfinite(now)):
            return self._verdict(
                self._hold(Zone.STOP, now), np.inf, np.nan, "", "the joint state or the time is not finite"
            )
        if person is not None and not all(
            np.all(np.isfinite(a)) for a in (person.centers, person.radii, person.velocity, person.stamp)
        ):
            return self._verdict(self._hold(Zone.STOP, now), np.inf, np.nan, "", "the person's geometry is not finite")
        age = np.inf if person is None else now - person.stamp
        if age > s.forget_after:  # no person seen (yet, or for forget_after): S_p at the default hand speed
            s_p = protective_separation(s.human_speed, 0.0, s)
            why = "no person seen yet" if person is None else f"the hand not seen for {age:.2f} s"
            return self._verdict(self._hold(Zone.REDUCED, now), np.inf, s_p, "", why)
        person, note = self._aged(person, now)
        d, v_r, away, _, stop = self.arm.measure(q, dq, person)
        v_r = np.maximum(v_r, 0.0)
        v_h = np.maximum(away @ person.velocity, 0.0)
        sp = protective_separation(v_h, v_r, s, stop)
        sp_free = protective_separation(s.human_speed, v_r, s, stop)
        gripper = self.arm.gripper
        contact = bool(np.any(d[gripper] < c.contact_distance))
        v_contact = self._contact_speed(q, d, away) if contact else np.inf
        intrude = ~gripper & (d < s.clearance)
        below = d < sp
        if contact:  # PFL governs: contact slower than the permitted contact speed is permitted
            below &= v_h + v_r > v_contact
        subject = ~gripper if contact else np.ones_like(gripper)
        if intrude.any() or below.any():
            i = int(np.argmin(np.where(intrude, d - s.clearance, np.where(below, d - sp, np.inf))))
            why = (
                f"{self.arm.links[i]} {d[i]:.3f} m from the hand, inside the {s.clearance:.3f} m clearance"
                if intrude[i]
                else f"{self.arm.links[i]} {d[i]:.3f} m from the hand < S_p {sp[i]:.3f} m"
                f" (hand {v_h[i]:.2f}, arm {v_r[i]:.2f} m/s toward each other)"
            )
            raw = Zone.STOP
        else:
            i = int(np.argmin(np.where(subject, d, np.inf)))
            raw = Zone.CONTACT if contact else Zone.REDUCED if np.any(d < sp_free) else Zone.FREE
            why = f"{self.arm.links[i]} {d[i]:.3f} m from the hand"
        zone = self._hold(raw, now)
        if zone is Zone.CONTACT and not contact:
            v_contact = self._contact_speed(q, d, away)
        s_p = float(sp_free[i] if zone is Zone.FREE else sp[i])
        if zone is not raw:
            why = f"{zone} held until clear for {s.resume_after:.2f} s ({raw} now: {why})"
        return self._verdict(zone, float(d[i]), s_p, self.arm.links[i], why + note, v_contact)

    def _aged(self, person: PersonGeometry, now: float) -> tuple[PersonGeometry, str]:
        """``person`` grown for its age (module docstring), and a note saying so."""
        s = self.cfg.separation
        age = now - person.stamp
        if age <= s.stale_after:
            return person, ""
        speed = max(0.0, float(np.linalg.norm(person.velocity)) - s.stale_speed_floor)
        grow = min(s.max_growth, s.stale_margin + speed * age)
        grown = dataclasses.replace(person, radii=person.radii + grow)
        return grown, f"; the hand seen {age:.2f} s ago, grown {grow:.3f} m"

    def _contact_speed(self, q: np.ndarray, d: np.ndarray, away: np.ndarray) -> float:
        """The permitted contact speed along the nearest gripper capsule's line to the hand."""
        g = np.flatnonzero(self.arm.gripper)
        toward = -away[g[np.argmin(d[g])]]
        load = self.cfg.contact.object_mass
        mass = max(effective_mass(self.arm.robot, q, toward, load, self.arm.data), self._iso_mass)
        return permitted_contact_speed(self.cfg.contact, mass)

    def _hold(self, raw: Zone, now: float) -> Zone:
        """Stricter at once; laxer after ``resume_after`` s of clear updates."""
        if _RANK[raw] >= _RANK[self._held]:
            self._held, self._since = raw, None
        elif self._since is None or now < self._since:
            self._since = now
        elif now - self._since >= self.cfg.separation.resume_after:
            self._held, self._since = raw, None
        return self._held

    def _verdict(
        self, zone: Zone, separation: float, s_p: float, nearest: str, why: str, v_contact: float = np.inf
    ) -> Verdict:
        limits = {
            Zone.FREE: None,
            Zone.REDUCED: self.cfg.separation.reduced_speed,
            Zone.CONTACT: min(self.cfg.separation.reduced_speed, v_contact),
            Zone.STOP: 0.0,
        }
        return Verdict(zone, separation, s_p, limits[zone], nearest, f"{zone}: {why}")
