"""Every weight, gain, threshold and switch of the per-frame QP (DESIGN.md §5).

A :class:`Config` is a frozen dataclass; presets are class methods. Weights are
*residual* weights: a term ``w r(x)`` contributes ``||w r(x)||^2`` to the cost, so
DESIGN.md's ``w_tau ||tau||^2 [0.03^2]`` is ``w_tau = 0.03`` here.

Presets:

* :meth:`Config.paper` — the published PhysDynPose/PIP choices: hard root
  supervision with the explicit-Euler lead (r_{t+2}, r_{t+1}), world-frame
  velocity-only linear PD (kp_r 3600, kd_r 60) on 20 joints, angular PD kp 2400 /
  kd 60 without velocity feed-forward, contact gated by the label only.
* :meth:`Config.default` — physdyn's settings (soft root supervision consistent
  with the semi-implicit integrator, pelvis-relative linear PD on all joints with
  kp 900 / kd 60, velocity feed-forward, proximity gating, a vertical root-force
  penalty against floating, a touchdown term for labelled feet).

  The weights w_ang = 12, w_drift = 200 (on a PD root target, ``root_kp`` 400 /
  ``root_kd`` 40), w_touch = 15 (touch_time 0.05 s, touch_lead 0.2 s,
  touch_range 0.3 m),
  w_root = 0.3 and the 1.0 s ``ground_smoothing`` were chosen on
  ``benchmarks/accuracy.py`` (simulated 4D-Humans + SLAM estimates of the CMU
  walk and the AIST++ dance at 30 fps, 3 seeds, flat floor, contacts estimated
  from the input: up to the foot lock's row given to ``refine`` at 30 fps, from
  the tilt correction's on estimated by ``refine`` itself on its 60 Hz
  reference), the other values being DESIGN.md's.
  Against the input estimate (MPJPE 123.2, PA-MPJPE 50.3, W-MPJPE 176.3 mm, RTE
  1.20 %, jitter 7.3, sliding 15.3 mm, 77 % of frames penetrating):

  ========================================  =====  ====  =====  ====  ====  ====  =====
  variant                                   MPJPE  PA    W      RTE   jit.  sl.   pen.
  ========================================  =====  ====  =====  ====  ====  ====  =====
  DESIGN.md's weights (1, 3, 0.1, no       127.2  55.0  194.4  1.62  24.4  12.9  1.2 %
  touchdown, one-step root target)
  one-step root target, w_drift 25,         122.8  51.8  171.0  1.37  19.9  11.7  1.0 %
  w_touch 3 / 0.1 s
  PD root target, w_touch 3 / 0.1 s         123.1  52.0  171.8  1.34  14.9  11.7  0.7 %
  touchdown 10 / 0.05 s, no lead            121.3  52.1  166.0  1.34  15.6  11.2  0.8 %
  touchdown lead 0.2 s, ground lift 0.1 s   119.8  52.0  164.5  1.34  15.9  10.8  0.8 %
  ground lift 1.0 s                         119.3  52.1  161.4  1.28  15.3  10.8  1.3 %
  w_touch 15                                117.4  52.0  163.9  1.28  17.5  10.2  0.9 %
  touch_range 0.3 m                         114.7  52.1  162.8  1.28  18.7   9.7  1.0 %
  these, labels with ``landing_lead``       112.9  52.4  166.9  1.27  18.5   8.6  0.3 %
  0.07 s
  and ``stance_ratio`` 2                    112.2  52.3  167.2  1.27  18.6   8.6  0.6 %
  foot_lock 0.75                            111.1  52.1  162.2  1.26  17.0   7.4  1.4 %
  ``tilt_correction``, labels estimated      92.8  52.0  159.8  1.21  15.7   6.3  1.2 %
  by ``refine`` (twice)
  w_drift 200                                92.3  52.1  151.6  1.20  15.4   6.4  1.3 %
  feet's heights held in the foot lock       92.8  52.2  148.5  1.20  15.0   6.2  1.1 %
  (``foot_lock.HOLD``)
  labels with ``still_time`` 0.3 s          88.8  52.5  155.5  1.20  15.2   5.5  1.6 %
  no-sliding rows anchored                  88.6  52.6  150.6  1.20  15.2   5.4  1.3 %
  (``slide_anchors``; the default)
  these without ``ground_reference``        94.1   54.2  177    1.21  -     4.23  2.7 %
  ========================================  =====  ====  =====  ====  ====  ====  =====

  A stronger angular term keeps the pose of the estimate (PA-MPJPE), root
  supervision its trajectory (RTE), the touchdown term lets labelled feet reach
  the floor, and the PD root target keeps the forces physical (``root_kp``).
  Stronger tracking still (w_ang 20, kp_ang 2000, w_drift 35 on the one-step
  target) made the ground carry 1.37 body weights on average on the noisy CMU
  walk of the tests, the root residual pulling down with 252 N (w_ang 12,
  kp_ang 900 and w_drift 25 on the same target: 1.07 and 44 N; the default:
  0.97 and 22 N up): the tracking was paid for with opposing virtual and
  contact forces. When these weights were chosen (before the tilt correction
  and the foot lock), DESIGN.md's weights scored better on the demo's
  synthetic corruption in W-MPJPE (114.6 against 121.1 mm), worse in MPJPE
  (40.1 against 39.8), PA-MPJPE (31.5 against 30.2), sliding (1.5 against 0.9
  mm) and forces (99th percentile of the ground reaction 2.9 against 1.9 body
  weights): these weights fit one error model. ``physdyn demo`` now reports
  W-MPJPE 111.3, MPJPE 39.7, PA-MPJPE 29.8 and sliding 0.8 mm for the default.
  See benchmarks/RESULTS.md for the full tables.
* The ablations on top of ``paper()``: :meth:`only_angular`, :meth:`only_linear`,
  :meth:`no_scene_no_root`.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Literal

import numpy as np

from physdyn.errors import InputError
from physdyn.io import atomic_write_text
from physdyn.scene import BESIDE_DEPTH

__all__ = ["PRESETS", "Config"]

LinearMode = Literal["relative", "velocity"]
RootMode = Literal["soft", "hard", "off"]
RootLead = Literal["next", "explicit"]


@dataclass(frozen=True)
class Config:
    """Configuration of :func:`physdyn.refine`.

    Attributes:
        name: Preset name, for reports.
        w_ang: Weight of the angular PD term E_theta (DESIGN.md: 1; see above).
        kp_ang: Angular stiffness [1/s^2].
        kd_ang: Angular damping [1/s]. The semi-implicit step damps by
            (1 - kd dt) per step, so kd dt must stay well below 2: kd 120 (with
            kp_ang 1500-2000) at the 60 Hz internal rate made the accuracy
            benchmark ring (jitter 150-220, foot sliding 40-50 mm against 11).
        ang_feedforward: Damp towards the reference velocity (kd (v_ref - v)) rather
            than towards zero (-kd v).
        velocity_smoothing: Standard deviation [frames] of the Gaussian that
            smooths the reference velocities (generalised and joint) before they
            enter the PD terms; 0 keeps raw finite differences. Estimator jitter is
            white: differentiated, it dominates the velocity feed-forward.
        root_smoothing: Standard deviation [frames] of the Gaussian that smooths
            the pelvis targets of root supervision: it is there against drift, and
            chasing frame-to-frame jitter costs root residual force.
        w_lin: Weight of the linear PD term E_r.
        kp_lin: Linear stiffness [1/s^2].
        kd_lin: Linear damping [1/s].
        lin_mode: ``"relative"``: positions and velocities relative to the pelvis;
            ``"velocity"``: the published world-frame target kp dt v_ref - kd v.
        lin_extremities: Track the feet and hands too (24 joints; else 20).
        w_tau: Weight of the joint-torque regulariser [1/(N m)].
        w_root: Weight of the root residual ("virtual force") regulariser
            (DESIGN.md: 0.1; 0.3 cut the mean root force on the benchmark walk
            from 752 to 562 N at the same pose accuracy).
        w_root_vertical: Extra weight on the world-vertical root residual force.
        w_lambda: Height-weighted contact-force regulariser: residual
            w_lambda max(d, lambda_min_height) lambda [1/(N m)].
        lambda_min_height: Floor of the height in that term [m].
        w_f: Regulariser on the pyramid coefficients (removes its force-free direction).
        w_acc: Regulariser on the accelerations: keeps the QP well posed when a term
            is switched off. ``only_linear`` leaves the hand and foot rotations to the
            torque term alone, whose weight on them is ~1e-6: ProxSuite then failed on
            196 of 200 frames of the CMU walk; with 0.01, 38 frames diverged; with
            0.1, 1. Against the PD terms (weight 1) it biases accelerations by ~1 %.
        w_touch: Weight of the touchdown term: a foot point labelled in contact
            but above the surface by d (0 < d < ``touch_range``) is drawn down
            along the normal at the speed d / ``touch_time`` (residual in m/s^2,
            like the PD terms). Without it, nothing but gravity brings a
            labelled foot down when the reference holds it up: the foot hovers,
            cannot push, and the root residual carries the body. With the
            1 s ``ground_smoothing``, 15 against 10 took, on the accuracy
            benchmark (3 seeds pooled, flat floor), MPJPE from 119.3 to 117.4,
            foot sliding from 10.8 to 10.2 mm, the mean root residual from 191 to
            177 N and the feet's share of the body weight from 0.82 to 0.86, with
            W-MPJPE from 161.4 to 163.9 and jitter from 15.3 to 17.5 (the ground
            truth's own: 18.8); on the demo, MPJPE 41.0 -> 39.8, W-MPJPE
            122.1 -> 121.1, sliding 1.2 -> 0.9 mm. 20 and 30 lowered sliding
            further (9.6, 8.9 mm) but W-MPJPE rose to 169 and 174.
        touch_range: Farthest a labelled point is drawn down from [m]. 0.3
            against 0.15 took, on the accuracy benchmark (3 seeds pooled, flat
            floor), MPJPE from 117.4 to 114.7, W-MPJPE from 163.9 to 162.8 and foot
            sliding from 10.2 to 9.7 mm, with PA-MPJPE 52.0 -> 52.1 and the same
            RTE, and better on all four scenes; the feet's share of the body weight
            on the real PHALP walk rose from 0.88 to 0.95, the demo was unchanged
            (MPJPE 39.8 -> 39.9). 0.5 gave 114 / 163 / 9.5 mm. The range keeps a
            labelled foot that the scene misses (a tread the scene does not have)
            from being pulled metres down.
        touch_time: Time to close the gap [s].
        touch_speed: Fastest the touchdown term draws a point down [m/s]: the
            asked speed is ``min(d / touch_time, touch_speed)``; None (the default):
            no limit. The uncapped term asks a foot still 8 cm up (the CMU walk's
            median in the lead frames) to land in 50 ms, and the QP meets that with
            the swing hip: its torque's 99th percentile in swing was 393 N m there,
            against 95-160 N m in the reference's own inverse dynamics (a helper's
            diagnosis). 0.5 m/s (one-off runs, ``refine``'s pipeline on the real
            recordings; hip swing 99th percentile / largest vertical force / feet's
            share): CMU walk 393 -> 287 N m / 6.12 -> 3.21 body weights / 0.940 ->
            0.923; PHALP walk 403 -> 319 / 2.36 -> 1.61 / 0.933 -> 0.895; AIST++ dance
            262 -> 164 / 2.00 -> 1.91 / 0.763 -> 0.719. It is the physically gentler
            choice, and not the default because the benchmark's estimates, whose feet
            hover, need the fast landing: on the accuracy benchmark (flat, 3 seeds)
            foot sliding 5.41 -> 7.3 mm and PA-MPJPE 52.6 -> 53.9, past the +5 % its
            target allows (1.0 m/s: 6.45 mm and 53.1).
        touch_lead: The touchdown term also draws down a point whose label
            turns on within this time [s] (the labels of the whole sequence are
            known), so it lands before it must push; 0 = from the label on (the
            paper has no touchdown term). On the accuracy benchmark (3 seeds
            pooled) 0.2 s against 0 took MPJPE from 121.3 to 119.8, W-MPJPE from
            166.0 to 164.5, foot sliding from 11.2 to 10.8 mm and the mean root
            residual from 182 to 175 N; longer leads gained less and less (0.5 s:
            118.9 / 164.3 / 10.7 / 175).
        foot_lock: Share of each contact's drift taken out of the reference
            before tracking (:func:`physdyn.foot_lock.lock_feet`: the labelled
            foot is translated towards one plant position per contact by bending
            the leg, and the offset fades out while the foot swings); 0 tracks
            the reference as it is (the paper). Without it the no-sliding rows
            hold the foot while the PD terms pull it after the sliding reference,
            and it jumps to catch up when its label ends. On the accuracy
            benchmark (3 seeds pooled, flat floor) 0.75 against 0 took foot
            sliding from 8.56 to 7.40 mm, W-MPJPE from 167 to 162 and MPJPE from
            112.2 to 111.1, PA-MPJPE 52.3 -> 52.1 (the 16 s chained walk of that
            time, one of its feet 3.2 cm above the floor in stance: sliding
            12.7 -> 10.0 mm, W-MPJPE 458 -> 450); 1.0 slid 7.5 mm at W-MPJPE 149
            but PA-MPJPE 52.8 (the +5 % limit), 0.5 7.66 mm at W-MPJPE 165. On
            the real PHALP walk (``--scene auto``-like floor, estimated labels)
            foot sliding on its
            hand-annotated contacts fell from 30.6 to 13.0 mm (the track: 48.9;
            benchmarks/RESULTS.md), the mean root residual from 539 to 488 N, and
            the feet's share of the body weight rose from 0.90 to 1.01; on the
            demo MPJPE 39.9 -> 38.4, W-MPJPE 121.6 -> 116.4.
        tilt_correction: Tilt the reference about its pelvis so that its
            labelled foot points lie on the scene (:func:`physdyn.tilt.correct_tilt`:
            roll and pitch fitted to the labelled points' heights, smoothed over
            0.3 s), before the foot lock; when the labels are estimated (neither
            given nor in the motion), they are estimated again on the corrected
            body and the tilt refitted (2 rounds): a tilted estimate lifts a
            planted foot out of the estimator's reach. Off in the paper.
            On the accuracy benchmark (3 seeds pooled, flat floor, w_drift 200)
            it took MPJPE from 112 to 92.3 mm (the input: 123.2), W-MPJPE from
            172 to 152, RTE from 1.23 to 1.20 % and foot sliding from 7.37 to
            6.38 mm, PA-MPJPE 52.2 -> 52.1; at w_drift 100 (*one-off*) fitting
            once on the input's labels gave MPJPE 96.0 and sliding 6.85 mm, the
            two rounds 92.8 and 6.33. The gain is as large as the estimate's
            lean: the error model's trunk is 12-15 deg off at the mean, while on
            the real PHALP walk the fitted tilt is 1.5 deg on average (3 at most)
            and foot sliding on its hand labels moved from 12.9 to 12.7 mm (the
            track: 48.9), the feet carrying 1.02 of the body weight. On upright
            motion capture it only tilts the body (the benchmark's clean CMU walk
            refined with ``default``: MPJPE 35.5 mm, 27.1 without it; the AIST++
            dance 20.0 and 14.5): ``physdyn refine --tilt auto`` turns it off there.
        root: ``"soft"``, ``"hard"`` (equality) or ``"off"`` root supervision.
        w_drift: Weight of soft root supervision (DESIGN.md: 3; see above). With
            ``tilt_correction`` the reference's root is better and can be followed
            harder: on the accuracy benchmark (3 seeds pooled, flat floor) 200
            against 100 took RTE from 1.214 to 1.196 % (the input: 1.204),
            W-MPJPE from 159.8 to 151.6 and MPJPE from 92.8 to 92.3 mm, at
            PA-MPJPE 52.1 against 52.05 and foot sliding 6.38 against 6.33 mm
            (the chained walk of that time: 9.83 against 9.75); 300 and 500 gained no
            more RTE (1.193) and cost PA-MPJPE (52.24, 52.29).
        root_kp: Stiffness [1/s^2] of root supervision as a PD on the pelvis,
            a = root_kp (r_{t+1} - p - dt v) + root_kd (v_ref - v); ``None`` = the
            one-step target of ``root_lead`` (kp = 1/dt^2: 3600 at 60 Hz, the
            paper). The one-step target asks for 36 m/s^2 per centimetre of
            error, which the QP buys with root residual and contact forces: on
            the accuracy benchmark (30 fps, seed 0) the PD 400 / 40 with
            w_drift 100 instead of the one-step target with w_drift 25 (both with
            w_touch 3 / 0.1 s) took the
            99th percentile of the total ground reaction force on the walk from
            3.9 to 1.5 body weights and the mean root residual force from 0.48
            to 0.27 body weights, jitter from 18.9 to 13.4, at MPJPE 139.7
            against 139.8 and PA-MPJPE 55.7 against 55.4 mm.
        root_kd: Damping [1/s] of that PD (40 = critically damped with 400).
        ground_reference: Raise the root targets where the reference's feet are
            inside the scene (:func:`physdyn.reference.ground_reference`), so root
            supervision does not pull the body into the floor; False = the paper.
        ground_smoothing: Gaussian sigma [s] of that lift. The lift follows the
            reference's penetration depth, which is mostly its leg-pose error: a
            slow lift corrects the sunk pelvis without copying that error into
            the root's height. On the accuracy benchmark (3 seeds, flat floor;
            measured with w_touch 10; its table of knobs in benchmarks/RESULTS.md)
            1.0 s against 0.1 s took RTE from 1.34 to 1.28 %, W-MPJPE from 164.5
            to 161.4 and MPJPE from 119.8 to 119.3 mm (PA-MPJPE 52.0 against
            52.1, penetrating frames 0.8 against 1.3 %); 0.5 s and 2 s scored
            RTE 1.29 and 1.27, W-MPJPE 162.5 and 165.4. The price is in the
            forces: the mean root residual rose from 195 to 201 N (walk) and from
            155 to 180 N (dance), the feet's mean share of the body weight fell
            from 0.82 to 0.81 and from 0.86 to 0.83. On the demo (also with
            w_touch 10), which climbs
            stairs, W-MPJPE went from 125.3 to 122.1 mm and the feet's mean
            height above the scene from 4.4 to 7.0 mm (MPJPE 41.0 both).
        swing_clearance: Raise an unlabelled foot of the reference where it cuts an
            object's top, before the edge (:func:`physdyn.swing.clear_tops`), so
            the QP does not lift it over the edge in one step; False = the paper.
        beside_depth: Where a reference foot point inside a solid stands, for its
            contact labels, the tilt correction and grounding: more than this
            below the top [m] and nearer one of the solid's sides, it is beside
            the solid, its clearance the one found out through that side on the
            height map (:meth:`physdyn.scene.Scene.clearance`); ``None`` = below
            the top (the paper). On the accuracy benchmark's stairs a drifting
            estimate's foot stood still 6 cm inside a stair's side, 19 cm below
            its top, 15 cm above the floor: it was labelled in contact there, and
            the tilt and grounding raised it onto the stair, 34 cm above the floor
            the ground truth walked on. 0.10 m (:data:`physdyn.scene.BESIDE_DEPTH`,
            the deepest cut :mod:`physdyn.swing` lifts) took ``default``'s MPJPE
            there from 91.3 to 89.8 mm, PA-MPJPE from 52.87 to 52.57 and W-MPJPE
            from 154.6 to 151.5 (3 seeds; 10 seeds: MPJPE 93.2 -> 91.8, PA-MPJPE
            55.72 -> 55.57, the room's MPJPE 92.4 -> 91.4); 0.05 and 0.15 m gave
            90.4 and 89.6 mm. Shallower depths also moved the real PHALP climb's
            feet off the boxes they land on (foot sliding on its hand labels 5.27
            -> 5.46 mm at 0.03 m, 5.55 at 0.05); at 0.10 it is as it was.
        root_lead: ``"next"``: reach r_{t+1} after this step (consistent with the
            semi-implicit step); ``"explicit"``: the paper's (r_{t+2} - r_{t+1}) / dt.
        mu: Friction coefficient of the 4-edge pyramids.
        max_force: Largest normal force of one contact point, in body weights;
            ``None`` for no cap (the paper). Human ground reaction forces peak
            near 2.5 body weights in running and 5 in hard landings. Without a
            cap, strong tracking terms can buy a kinematic target with any force:
            one toe pushed 27.8 kN on a stair of the demo and launched the body.
        max_root_force: Largest component of the root residual ("virtual")
            force [body weights]; ``None`` for no cap (the paper). Capped at
            5 body weights per foot point alone, the demo's root residual still
            spiked to 21 kN for one frame to buy the same launch.
        gate_ramp: Width of the band under ``gate_distance`` in which a point's
            normal force cap (``max_force``) falls linearly to zero at the gate [m]:
            a contact that stiffens as it closes rather than a switch. None (the
            default): the whole cap up to the gate and none beyond it (without a
            gate, no ramp). With the switch, a stance heel hovering at the gate's
            height pushes 0.6-0.9 body weights in one frame and nothing in the next
            (the CMU walk at 120 fps, ``refine --scene floor --tilt off``). 0.02 took
            the frames whose total vertical force jumps by more than half a body
            weight there from 77 to 39 of 994 (the largest force 6.12 -> 5.33 body
            weights) and on the AIST++ dance from 58 to 39 of 720, for the feet's
            share of the body weight 0.940 -> 0.915 and 0.763 -> 0.726 (one-off runs),
            with the accuracy benchmark's tables within 0.1 mm. It is not the default
            because it contradicts the no-sliding rows, which hold a labelled point up
            to ``slide_gate`` (the gate's 3 cm) with friction its ramped cap can no
            longer supply: on the optimizer benchmark's dance the hot start solved
            92.9 % of the frames instead of 99.8 %, and 4 of 1000 frames were solved
            only without the no-sliding rows; on a moved-box draw of the zero-lag
            PHALP climb a foot joint then met a box edge (``depenetration_speed``).
        gate_distance: A point farther than this from the surface may not push [m];
            ``None`` gates by the label only.
        contact_threshold: A label >= this is "in contact".
        no_sliding: Add the no-sliding rows for points in contact.
        slide_eps: Tangential velocity allowed in contact [m/s].
        slide_anchors: The no-sliding rows hold a planted point where it was
            planted, not only still (``FrameReference.anchor``); off in ``paper``,
            whose rows bound the velocity alone. The velocity rows miss the
            step's second-order term: on the accuracy benchmark's CMU walk (flat
            floor, 3 seeds, refined at 60 Hz) planted points crept by up to 15 mm
            over holds of a second or more without anchors; with them 21 of 22
            such holds end within 1 mm of where they began (one 4.9 mm). The
            metrics moved little: MPJPE 88.8 -> 88.6, PA-MPJPE 52.5 -> 52.6,
            W-MPJPE 155.5 -> 150.6, sliding 5.46 -> 5.41 mm, penetrating frames
            1.6 -> 1.3 %.
        slide_gate: No-sliding applies to a labelled point only while it is within
            this distance of the surface [m]; ``None`` follows the label alone (the
            paper). A point in the air cannot be planted: with label-only rows, a
            label that outlasts the real contact (or a reference foot floating a
            few cm above the floor) freezes a foot in the air while the root is
            pulled along, and the root residual diverges (see benchmarks/RESULTS.md).
        slide_release: A labelled point h above ``slide_gate`` may slide at most
            ``slide_eps + h / slide_release`` [m/s] along the surface (a time [s]):
            released gradually, not all at once; ``None`` (the default): free above
            the gate. Free, a toe crossing the gate while its label holds jumps by
            the tracking error it was held against (4 cm in one 60 Hz step on the
            real PHALP walk). On the accuracy benchmark (flat floor, 3 seeds; its
            knob table, and for the jitter a run of the whole benchmark with it on)
            0.03 s took foot sliding from 5.41 to 4.75 mm and jitter from 15.2 to
            13.6, for W-MPJPE 151 -> 156 mm and PA-MPJPE 52.55 -> 52.60 mm, and the
            real PHALP walk's sliding on its hand labels from 13.1 to 11.3 mm. It is not the
            default because a point above the gate cannot push: what holds it is the
            root residual (the walk's 147 -> 166 N), and a foot that hovers labelled
            for long is held against the body (a swing foot caught by a post, with
            the other hovering 3-4.5 cm up: one frame diverged and was reset, where
            free it had none). ``paper`` gates by the label alone (``slide_gate`` None).
        w_hover: Weight of a soft term that keeps a labelled foot point's tangential
            velocity at zero while it is above ``slide_gate`` (and below
            ``touch_range``), ``w (t . J a + t . J v / dt)`` along both tangents: where
            the no-sliding rows stop, the foot is held softly, not released at once.
            0 (off) by default. On the accuracy benchmark (flat floor, 3 seeds; its
            knob table) 10 / 30 / 100 gave foot sliding 4.95 / 4.62 / 4.33 mm (5.41
            off) at W-MPJPE 151 / 151 / 162 mm (151) and PA-MPJPE 52.6 / 52.7 / 52.8
            (52.5); at 30 on 10 seeds 4.43 mm (5.46 off, -72 % of the input's), W-MPJPE
            155 (154). At 30 (real tracks measured on 2026-12-23, before the
            front-end's sole points turned with the heading) the real PHALP walk's
            sliding on its hand labels went 13.1 -> 11.0 mm, but a point that cannot
            push is held by the torques and the root residual (the walk's 147 -> 171
            N), the real climb refined at 60 fps had its feet's vertical force's 99th
            percentile go 1.75 -> 2.23 body weights (one step of 2.65 at 1.43 s, where
            no point was held: the state differed after the earlier holds), and a
            swing foot driven into a post rose 6.4 cm in one step (5.9 off): not
            vetted enough to be the default.
        non_penetration: Add the non-penetration rows (foot points and joints).
        depenetration_speed: Fastest a joint found inside the scene is moved out
            [m/s]: its row asks ``n . v_next >= min(-d / dt, depenetration_speed)``
            (physics engines' "maximum depenetration velocity"); None (the default):
            all of it in one step, as DESIGN.md words the row. Foot points always
            keep the whole step: a landing toe found inside a top must be out at
            once (capped at 0.5 m/s too, toes stayed up to 35 mm inside boxes). A
            joint can get inside: the rows of the joints beside a riser are the
            height map's, which sees the floor in front of it (the foot joints take
            walls as the foot points do, but not while lifted over an edge). With
            ``gate_ramp``
            0.02, on one of the accuracy benchmark's moved-box draws of the zero-lag
            PHALP climb, a foot joint 19.6 mm into a box's edge was asked out at
            1.2 m/s in one 60 Hz step: the QP met it with the root residual at its
            cap, a 2.9 kN heel push and a toe thrown 17 cm, 19.2 mm into the next box
            (with the reference read on the exact top over a riser's cell, 107 mm).
            0.5 m/s stops that (the deepest step of the 20 draws 0.9 mm; 1.0 m/s:
            10.3) but slows the joints' normal exits: the zero-lag climb on its own
            boxes slid 6.7 mm on the hand labels instead of 5.5, the feet's share
            0.90 instead of 0.92 (one-off runs of the benchmark). The default code
            does not meet the case (0.9 mm at worst, RESULTS.md), so the cap stays
            off. Giving the joints near a solid the mesh's nearest surface as their
            row instead (so that they never enter) also left no step inside a box but
            cost more: 8.0 mm and 0.86 on that climb, and a leg stopped by a post the
            reference walks through diverged and was reset; the foot joints alone
            taking walls moved the zero-lag climb's worst moved-box sliding 9.6 -> 9.1 mm
            and its root residual in the air 753 -> 766 N, the rest by at most 1 N.
        use_scene: Use the scene; if False, a flat floor at the lowest reference
            foot height is used instead (the no-scene ablation).
        eps_abs: ProxSuite absolute accuracy, and the tolerance to which the
            active-set hot start must satisfy the QP's optimality conditions.
        eps_primal_inf: ProxSuite primal infeasibility threshold.
        max_iter: ProxSuite iteration limit on every solve (fallbacks included).
        rho: ProxSuite's primal proximal parameter. H is positive definite here, so
            it can be far below ProxSuite's 1e-6: 1e-8 took the mean iterations on
            the noisy CMU walk from 14.5 to 9.7 (99th percentile 75 -> 30).
        mu_in: ProxSuite's initial proximal parameter of the inequalities, passed
            on every update (its default 0.1 is restarted each frame): 1e-4 cut the
            iterations from 14.9 to 10.2 and the solve time by 25 % on the same walk.
        active_set_trials: KKT solves of the active-set hot start
            (:mod:`physdyn.active_set`) tried before ProxSuite on each frame: the
            previous frame's tight rows, corrected the primal-dual active-set way,
            accepted only when the KKT conditions hold to ``eps_abs``. 0 solves
            every frame with ProxSuite. On the optimizer benchmark's 1500 recorded
            QPs, 3 / 5 / 10 / 20 trials were accepted on 89 / 98 / 99.7 / 99.7 % of
            the frames and took 0.50 / 0.35 / 0.31 / 0.31x the time of ProxSuite
            alone (benchmarks/RESULTS.md, "QP solver"): a refused hot start costs
            its trials and then ProxSuite's solve.
        lift_margin: Clearance added when a state is placed out of the scene [m].
        min_fps: Inputs below this rate are up-sampled by the smallest integer
            factor that reaches it, refined, and returned at their own rate
            (every k-th frame); a 1/30 s step is too long for the contact and PD
            terms (measured: 7 of 67 frames diverged on a 30 fps PHALP walk).
            0 runs every input at its own rate.
        reset_distance: If a joint of the state is farther than this from its
            reference [m], the state restarts from the reference, lifted out of the
            scene (status ``RESET_DIVERGED``); ``None`` never resets.
    """

    name: str = "default"
    w_ang: float = 12.0
    kp_ang: float = 900.0
    kd_ang: float = 60.0
    ang_feedforward: bool = True
    velocity_smoothing: float = 1.5
    root_smoothing: float = 1.5
    w_lin: float = 1.0
    kp_lin: float = 900.0
    kd_lin: float = 60.0
    lin_mode: LinearMode = "relative"
    lin_extremities: bool = True
    w_tau: float = 0.03
    w_root: float = 0.3
    w_root_vertical: float = 0.3
    w_lambda: float = 10.0
    lambda_min_height: float = 0.005
    w_f: float = 1e-3
    w_acc: float = 0.1
    w_touch: float = 15.0
    touch_range: float = 0.3
    touch_time: float = 0.05
    touch_speed: float | None = None
    touch_lead: float = 0.2
    foot_lock: float = 0.75
    tilt_correction: bool = True
    root: RootMode = "soft"
    w_drift: float = 200.0
    root_kp: float | None = 400.0
    root_kd: float = 40.0
    ground_reference: bool = True
    ground_smoothing: float = 1.0
    swing_clearance: bool = True
    beside_depth: float | None = BESIDE_DEPTH
    root_lead: RootLead = "next"
    mu: float = 0.6
    max_force: float | None = 5.0
    max_root_force: float | None = 2.0
    gate_distance: float | None = 0.03
    gate_ramp: float | None = None
    contact_threshold: float = 0.5
    no_sliding: bool = True
    slide_eps: float = 1e-3
    slide_anchors: bool = True
    slide_gate: float | None = 0.03
    slide_release: float | None = None
    w_hover: float = 0.0
    non_penetration: bool = True
    depenetration_speed: float | None = None
    use_scene: bool = True
    eps_abs: float = 1e-5
    eps_primal_inf: float = 1e-8
    max_iter: int = 200
    rho: float = 1e-8
    mu_in: float = 1e-4
    active_set_trials: int = 10
    lift_margin: float = 0.0
    min_fps: float = 50.0
    reset_distance: float | None = 0.5

    def __post_init__(self) -> None:
        for f in fields(self):
            val, kind = getattr(self, f.name), str(f.type)
            if kind == "bool":
                if not isinstance(val, bool | np.bool_):
                    raise InputError("Config", f.name, "true or false", repr(val))
                object.__setattr__(self, f.name, bool(val))
            elif kind in ("float", "float | None", "int"):
                if val is None and kind == "float | None":
                    continue
                whole = kind == "int"
                number = isinstance(val, int | float | np.integer | np.floating)
                if number and not isinstance(val, bool) and (not np.isfinite(val) or val < 0):
                    raise InputError("Config", f.name, "a finite, non-negative number", repr(val))
                if not number or isinstance(val, bool) or (whole and val != int(val)):
                    what = {"int": "an integer", "float": "a number"}.get(kind, "a number or none")
                    raise InputError("Config", f.name, what, repr(val))
                object.__setattr__(self, f.name, int(val) if whole else float(val))
        choices = {
            "lin_mode": ("relative", "velocity"),
            "root": ("soft", "hard", "off"),
            "root_lead": ("next", "explicit"),
        }
        for key, ok in choices.items():
            if getattr(self, key) not in ok:
                raise InputError("Config", key, f"one of {ok}", repr(getattr(self, key)))
        gate, ramp = self.gate_distance, self.gate_ramp
        if gate is not None and ramp is not None and ramp > gate:  # no gate: no ramp
            raise InputError(
                "Config",
                "gate_ramp",
                f"at most gate_distance ({self.gate_distance}) [m], or none",
                repr(self.gate_ramp),
            )
        if self.slide_release is not None and self.slide_release <= 0.0:
            raise InputError(
                "Config",
                "slide_release",
                "a positive time [s], or none (off)",
                repr(self.slide_release),
            )
        if self.foot_lock > 1.0:
            raise InputError("Config", "foot_lock", "a share in [0, 1]", repr(self.foot_lock))
        if self.max_iter < 1:
            raise InputError("Config", "max_iter", "a positive integer", repr(self.max_iter))
        if self.active_set_trials < 0:
            raise InputError(
                "Config", "active_set_trials", "0 (off) or more", repr(self.active_set_trials)
            )

    # ----------------------------------------------------------------- presets
    @classmethod
    def default(cls) -> Config:
        """Physdyn's best settings (see the module docstring)."""
        return cls()

    @classmethod
    def paper(cls) -> Config:
        """The published formulation and values (the baseline)."""
        return cls(
            name="paper",
            kp_ang=2400.0,
            kd_ang=60.0,
            ang_feedforward=False,
            velocity_smoothing=0.0,
            root_smoothing=0.0,
            kp_lin=3600.0,
            kd_lin=60.0,
            lin_mode="velocity",
            lin_extremities=False,
            w_root=0.1,
            w_root_vertical=0.0,
            w_touch=0.0,
            w_hover=0.0,
            foot_lock=0.0,
            tilt_correction=False,
            ground_reference=False,
            swing_clearance=False,
            beside_depth=None,
            w_ang=1.0,
            root="hard",
            root_lead="explicit",
            root_kp=None,
            gate_distance=None,
            gate_ramp=None,
            depenetration_speed=None,
            slide_gate=None,
            slide_release=None,
            slide_anchors=False,
            max_force=None,
            max_root_force=None,
        )

    @classmethod
    def only_angular(cls) -> Config:
        """Paper ablation: E_theta only (no linear PD)."""
        return replace(cls.paper(), name="only_angular", w_lin=0.0)

    @classmethod
    def only_linear(cls) -> Config:
        """Paper ablation: E_r only (no angular PD)."""
        return replace(cls.paper(), name="only_linear", w_ang=0.0)

    @classmethod
    def no_scene_no_root(cls) -> Config:
        """Paper ablation: flat floor at the lowest foot height, no root supervision."""
        return replace(cls.paper(), name="no_scene_no_root", use_scene=False, root="off")

    @classmethod
    def preset(cls, name: str) -> Config:
        """A preset by name (``default``, ``paper``, ``only_angular``, ...).

        Raises:
            InputError: For an unknown name.
        """
        if name not in PRESETS:
            raise InputError("--preset", "preset", f"one of {', '.join(PRESETS)}", repr(name))
        return getattr(cls, name)()

    # ------------------------------------------------------------ round trips
    def to_dict(self) -> dict[str, Any]:
        """Plain dict of all fields."""
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any], source: str = "config") -> Config:
        """Build from a dict; unknown keys are an error (a typo is not silently ignored)."""
        if not isinstance(data, dict):
            found = "null" if data is None else f"{type(data).__name__} {repr(data)[:40]}"
            raise InputError(source, "(json)", "an object of Config fields {name: value}", found)
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(data) - known)
        if unknown:
            raise InputError(
                source, unknown[0], f"one of the Config fields {sorted(known)}", "an unknown key"
            )
        try:
            return cls(**data)
        except InputError as exc:  # the file's name, not "Config"
            raise InputError(source, exc.field, exc.expected, exc.found, exc.hint) from None

    def to_json(self) -> str:
        """JSON text of the config."""
        return json.dumps(self.to_dict(), sort_keys=True)

    @classmethod
    def from_json(cls, text: str, source: str = "config") -> Config:
        """Parse :meth:`to_json` output."""
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise InputError(source, "(json)", "valid JSON", str(exc)) from exc
        return cls.from_dict(data, source)

    def to_toml(self) -> str:
        """TOML text of the config (one flat table; ``None`` is written as ``"none"``)."""
        lines = ["[physdyn]"]
        for key, val in self.to_dict().items():
            if val is None:
                lines.append(f'{key} = "none"')
            elif isinstance(val, bool):
                lines.append(f"{key} = {'true' if val else 'false'}")
            elif isinstance(val, str):
                lines.append(f"{key} = {json.dumps(val)}")
            elif isinstance(val, float):
                lines.append(f"{key} = {val!r}")
            else:
                lines.append(f"{key} = {val}")
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, text: str, source: str = "config") -> Config:
        """Parse TOML with a ``[physdyn]`` table; a missing key keeps its default.

        ``gate_distance = "none"`` means ``None`` (label-only gating).
        """
        try:
            import tomllib
        except ModuleNotFoundError:  # Python 3.10
            import tomli as tomllib  # type: ignore[no-redef, unused-ignore]
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError(source, "(toml)", "valid TOML", str(exc)) from exc
        table = {k: (None if v == "none" else v) for k, v in data.get("physdyn", data).items()}
        return cls.from_dict(table, source)

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write ``.json`` or ``.toml`` (by suffix), atomically."""
        path = Path(path)
        text = self.to_toml() if path.suffix == ".toml" else self.to_json()
        return atomic_write_text(path, text)

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Config:
        """Read a ``.json`` or ``.toml`` config file."""
        path = Path(path)
        if not path.is_file():
            raise InputError(str(path), "(file)", "an existing config file", "no such file")
        text = path.read_text()
        if path.suffix == ".toml":
            return cls.from_toml(text, str(path))
        return cls.from_json(text, str(path))


PRESETS = ("default", "paper", "only_angular", "only_linear", "no_scene_no_root")
