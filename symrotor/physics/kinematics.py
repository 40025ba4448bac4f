"""Blade kinematics: frames, section positions and pitch in body axes (CasADi SX).

Axes (shared model conventions): body x forward, y right, z down, origin at the
aircraft CG. Shaft axes: hub at ``(fuselage.hub_x, 0, fuselage.hub_z)``, shaft tilted
forward by ``rotor.shaft_tilt``; ``x_s`` points aft (psi = 0 over the tail), ``y_s``
starboard, ``z_s`` up along the shaft. The rotor turns counterclockwise seen from
above, so the blade at azimuth psi points along ``cos psi x_s + sin psi y_s``.

Blade frame before pitch: ``e_r`` radial outward, ``e_t`` in the direction of rotation
(lead), ``e_n`` normal to the disk (up); precone rotates ``e_r`` up by ``rotor.precone``
(about ``-e_t``), so the blade axis passes through the shaft axis (as in
``symrotor.structure``). A section at station r (distance along the preconed axis
from the shaft) with modal coordinates q sits at::

    r_EA = hub + (r + u) e_r + v e_t + w e_n,   u = -1/2 q^T G(r) q   (foreshortening)

w, v the flap and lag mode shapes and G the foreshortening integral of
``BladeModes.evaluate``. Its chord line is rotated nose up by the total pitch
theta = control + twist r/R + elastic torsion about the blade axis. The section frame
used for aerodynamics also turns with the local slopes (lag slope v' about e_n, then
flap slope w' about the chord-wise axis), so U_T, U_P are resolved in the deformed
frame. The inertia points turn with the pitch only (Bernoulli-Euler beam: the FE
modes carry no rotary inertia of bending, and the in-vacuum linearisation reproduces
the FE frequencies).
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

__all__ = ["BladeAxes", "SectionPoint", "blade_axes", "collective_pitch", "hub_position",
           "section_point", "shaft_axes", "IBC_HARMONICS"]

IBC_HARMONICS = (2, 3, 4, 5, 6)


def shaft_axes(shaft_tilt: float) -> np.ndarray:
    """Columns x_s (aft), y_s (starboard), z_s (up) of the shaft axes in body axes [-].

    Parameters
    ----------
    shaft_tilt : float [rad]
        Forward tilt of the shaft (its top leans forward).
    """
    c, s = np.cos(shaft_tilt), np.sin(shaft_tilt)
    return np.array([[-c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, -c]])


def hub_position(config) -> np.ndarray:
    """Hub centre in body axes relative to the CG [m]."""
    return np.array([config.fuselage.hub_x, 0.0, config.fuselage.hub_z])


@dataclass(frozen=True)
class BladeAxes:
    """Blade frame before pitch, in body axes (SX 3-vectors): e_r (preconed), e_t, e_n."""

    e_r: ca.SX
    e_t: ca.SX
    e_n: ca.SX


def blade_axes(psi, shaft: np.ndarray, precone: float) -> BladeAxes:
    """Blade frame at azimuth psi [rad] with precone [rad], in body axes."""
    x_s, y_s, z_s = (ca.DM(shaft[:, k]) for k in range(3))
    radial = ca.cos(psi) * x_s + ca.sin(psi) * y_s
    lead = -ca.sin(psi) * x_s + ca.cos(psi) * y_s
    cb, sb = np.cos(precone), np.sin(precone)
    return BladeAxes(e_r=cb * radial + sb * z_s, e_t=lead, e_n=-sb * radial + cb * z_s)


def collective_pitch(psi, controls: dict) -> ca.SX:
    """Root pitch of a blade at azimuth psi from the pilot and IBC inputs [rad].

    theta = theta0 + theta1c cos psi + theta1s sin psi
            + sum_{k=2..6} (theta_kc cos k psi + theta_ks sin k psi)

    ``controls`` maps input names to SX expressions; missing names count as 0.
    """
    pitch = controls.get("theta0", 0.0) + controls.get("theta1c", 0.0) * ca.cos(psi) \
        + controls.get("theta1s", 0.0) * ca.sin(psi)
    for k in IBC_HARMONICS:
        pitch = pitch + controls.get(f"theta{k}c", 0.0) * ca.cos(k * psi) \
            + controls.get(f"theta{k}s", 0.0) * ca.sin(k * psi)
    return pitch


@dataclass(frozen=True)
class SectionPoint:
    """A blade section's reference (elastic-axis) point and frames, in body axes.

    Attributes
    ----------
    position : SX (3,) [m]
        Elastic-axis point relative to the CG.
    span, lead, normal : SX (3,)
        Deformed section frame before pitch (slopes applied): span-wise, in-plane lead,
        normal (up). U_T and U_P are resolved on ``lead`` and ``normal``.
    chord, chord_normal : SX (3,)
        Chord direction towards the leading edge and its normal after pitch, in the
        deformed frame (aerodynamic moment axis is ``span``): ``cos(pitch) lead +
        sin(pitch) normal`` and ``-sin(pitch) lead + cos(pitch) normal`` (the section's
        pitch rate, ``symrotor.aerodynamics.section_pitch_rate``, relies on it).
    inertial_chord : SX (3,)
        Chord direction towards the leading edge rotated by the pitch only (used for
        the inertia points, see the module docstring).
    pitch : SX [rad]
        Total section pitch (control + twist + elastic torsion).
    """

    position: ca.SX
    span: ca.SX
    lead: ca.SX
    normal: ca.SX
    chord: ca.SX
    chord_normal: ca.SX
    inertial_chord: ca.SX
    pitch: ca.SX


def section_point(axes: BladeAxes, hub: np.ndarray, r: float, shapes: dict, q, pitch
                  ) -> SectionPoint:
    """Deformed section at station r [m].

    Parameters
    ----------
    axes : BladeAxes
    hub : ndarray (3,) [m]
        Hub centre in body axes.
    r : float or SX [m]
        Station along the preconed blade axis from the shaft axis.
    shapes : dict
        Mode shape values at r: ``w, v, phi, dw, dv`` (n_modes,) and
        ``foreshortening`` (n_modes, n_modes), numbers or SX (station parameters).
    q : SX (n_modes,)
        Modal coordinates of this blade.
    pitch : SX [rad]
        Control pitch plus twist at this station (elastic torsion added here).
    """
    shp = {k: val if isinstance(val, (ca.SX, ca.MX)) else ca.DM(np.asarray(val, dtype=float))
           for k, val in shapes.items()}
    w, v, twist = ca.dot(shp["w"], q), ca.dot(shp["v"], q), ca.dot(shp["phi"], q)
    dw, dv = ca.dot(shp["dw"], q), ca.dot(shp["dv"], q)
    u = -0.5 * ca.dot(q, ca.mtimes(shp["foreshortening"], q))
    hub = hub if isinstance(hub, (ca.SX, ca.MX)) else ca.DM(hub)
    position = hub + (r + u) * axes.e_r + v * axes.e_t + w * axes.e_n
    # deformed frame: lag slope about e_n, then flap slope about the rotated lead axis
    cz, sz = ca.cos(dv), ca.sin(dv)
    span1 = cz * axes.e_r + sz * axes.e_t
    lead = -sz * axes.e_r + cz * axes.e_t
    cf, sf = ca.cos(dw), ca.sin(dw)
    span = cf * span1 + sf * axes.e_n
    normal = -sf * span1 + cf * axes.e_n
    theta = pitch + twist
    ct, st = ca.cos(theta), ca.sin(theta)
    return SectionPoint(position=position, span=span, lead=lead, normal=normal,
                        chord=ct * lead + st * normal, chord_normal=-st * lead + ct * normal,
                        inertial_chord=ct * axes.e_t + st * axes.e_n, pitch=theta)
