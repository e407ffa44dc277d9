#!/usr/bin/env bash
# Every run behind docs/results, in the order they were made (about 2 hours
# on 2 cores). Run from the repository root; runs/ is scratch space.
#   bash docs/results/reproduce.sh [tg|ars|ppo|figures|all]
set -euo pipefail
cd "$(dirname "$0")/../.."
what=${1:-all}
cargo build --release --locked -p pmtg-ars -p pmtg-server
A=./target/release/pmtg-ars
export PMTG_SERVER_BIN="$PWD/target/release/pmtg-server"
PY=${PY:-.venv-train/bin/python}   # a venv with ./client-py ./training

if [ "$what" = tg ] || [ "$what" = all ]; then
  # Open-loop TG pre-optimisation, from the earlier hand-set TG.
  START="--config tg_swing_center=0 --config tg_extension_amplitude=0.25 --config tg_extension_difference=0 --config tg_swing_fraction=0.25 --config tg_nominal_frequency=2 --config tg_nominal_amplitude=0.4 --config tg_nominal_height=0"
  # The walk over 25 s episodes (session 5): scored over 10 s, session 3's fell in the reference at 11.8 s.
  $A optimize-tg $START --target-speed 0.4 --generations 25 --episodes 3 --episode-seconds 25 --out docs/results/tg-walk
  $A optimize-tg $START --target-speed 0.8 --generations 25 --episodes 3 --out docs/results/tg-fast
  $A optimize-tg $START --config gait=bound --config tg_swing_fraction=0.5 --target-speed 0.4 --generations 25 --episodes 3 --out docs/results/tg-bound
  # Session 6: the fast walk and the bound over 25 s episodes too. Both work only here (open loop
  # in the reference: the fast walk 12.9 m against 19.7 m, the bound falls), so the committed
  # fast and bound TGs stay session 3's; these are kept, flagged, for their ARS runs below.
  $A optimize-tg $START --target-speed 0.8 --generations 25 --episodes 3 --episode-seconds 25 --out docs/results/tg-fast25
  $A optimize-tg $START --config gait=bound --config tg_swing_fraction=0.5 --target-speed 0.4 --generations 25 --episodes 3 --episode-seconds 25 --out docs/results/tg-bound25
fi

if [ "$what" = ars ] || [ "$what" = all ]; then
  # ARS, 8 directions, 1,000-rollout budget, on session 4's model (contact_prediction_distance 2 mm).
  # The slow walk from the env default TG (session 2's walk TG), 3 seeds; the same with domain
  # randomisation, 3 seeds; the fast walk from session 3's fast TG; vanilla ARS.
  R_SPEC="friction=0.7:1.3,mass_scale=0.85:1.15,motor_strength=0.8:1.2,latency=0:0.02,imu_noise=0:0.02,ground_contact_frequency=50:110,self_contact_frequency=20:240"
  for s in 1 2 3; do $A train --seed $s --randomize "$R_SPEC" --out runs/walk-pmtg-rand-seed$s; done
  for s in 1 2 3; do $A train --seed $s --out runs/walk-pmtg-seed$s; done
  # Session 5: the slow walk from the walk TG searched over 25 s episodes, 3 seeds.
  for s in 1 2 3; do $A train --seed $s --config-file docs/results/tg-walk/tg.toml --out runs/walk-pmtg-tg25-seed$s; done
  $A train --seed 1 --config-file docs/results/tg-fast/tg.toml --config v_max=0.8 --out runs/fast-pmtg-seed1
  for s in 1 2 3; do $A train --seed $s --config controller=reactive --out runs/walk-vanilla-seed$s; done
  $A train --seed 1 --config-file docs/results/tg-bound/tg.toml --out runs/bound-pmtg-seed1
  # Session 6: the two-layer MLP (issue 14), 3 seeds; the 25 s walk TG with moderate domain
  # randomisation and with its amplitude capped at 0.55 rad (transfer hypotheses, issue 10);
  # the fast walk and the bound from session 6's 25 s TGs.
  for s in 1 2 3; do $A train --seed $s --policy mlp:64,64 --config-file docs/results/tg-walk/tg.toml --out runs/walk-pmtg-tg25-mlp-seed$s; done
  for s in 1 2 3; do $A train --seed $s --policy mlp:64,64 --step-size 0.005 --config-file docs/results/tg-walk/tg.toml --out runs/walk-pmtg-tg25-mlp-step005-seed$s; done
  $A train --seed 1 --config-file docs/results/tg-walk/tg.toml --out runs/walk-pmtg-tg25-rand-seed1 \
    --randomize friction=0.8:1.2,mass_scale=0.9:1.1,motor_strength=0.85:1.15,latency=0:0.02,imu_noise=0:0.02,ground_contact_frequency=40:120
  $A train --seed 1 --config-file docs/results/tg-walk/tg.toml --config tg_amplitude_cap=0.55 --out runs/walk-pmtg-tg25-cap055-seed1
  $A train --seed 1 --config-file docs/results/tg-fast25/tg.toml --config v_max=0.8 --out runs/fast-pmtg-tg25-seed1
  $A train --seed 1 --config-file docs/results/tg-bound25/tg.toml --out runs/bound-pmtg-tg25-seed1
  # Session 15: the speed observed (not the paper's observation; docs/fidelity.md, session 15).
  for s in 1 2 3; do $A train --seed $s --config speed_observation_tau=0.3 --out runs/walk-speedobs-seed$s; done
  # Session 16: the same, paid to keep off the side rails (self_contact_cost; docs/fidelity.md, session 16).
  for s in 1 2 3; do $A train --seed $s --config speed_observation_tau=0.3 --config self_contact_cost=0.0005 --out runs/walk-railcost-seed$s; done
  # Session 17: attempt 9, the same with domain randomisation (slow and fast walk); attempt 10, the
  # speed error's integral observed too (speed_integral_limit; docs/fidelity.md, session 17).
  for s in 1 2 3; do $A train --seed $s --config speed_observation_tau=0.3 --config self_contact_cost=0.0005 --randomize "$R_SPEC" --out runs/walk-rand-seed$s; done
  $A train --seed 1 --config-file docs/results/tg-fast/tg.toml --config v_max=0.8 --config speed_observation_tau=0.3 --config self_contact_cost=0.0005 --randomize "$R_SPEC" --out runs/fast-rand-seed1
  for s in 1 2 3; do $A train --seed $s --config speed_observation_tau=0.3 --config self_contact_cost=0.0005 --config speed_integral_limit=0.3 --out runs/walk-pi-seed$s; done
  $A train --seed 1 --config-file docs/results/tg-fast/tg.toml --config v_max=0.8 --config speed_observation_tau=0.3 --config self_contact_cost=0.0005 --config speed_integral_limit=0.3 --out runs/fast-pi-seed1
  # Attempt 10's setup (session 17), the base of the session 18-19 runs, and the fast walk's TG and v_max.
  PI=(--config speed_observation_tau=0.3 --config self_contact_cost=0.0005 --config speed_integral_limit=0.3)
  FAST=(--config-file docs/results/tg-fast/tg.toml --config v_max=0.8)
  # Session 18: attempt 11, a sharper speed reward (sigma_ratio; docs/fidelity.md, session 18).
  for s in 1 2 3; do $A train --seed $s "${PI[@]}" --config sigma_ratio=0.25 --out runs/walk-sharp-seed$s; done
  $A train --seed 1 "${FAST[@]}" "${PI[@]}" --config sigma_ratio=0.25 --out runs/fast-sharp-seed1
  # Session 19: attempt 12, attempt 11 with the residuals bounded at 0.1 rad (the fast walk: attempt 10
  # with it); attempt 11's recipe on fresh seeds 4-6 and attempt 10's fast walk on seed 2 (docs/fidelity.md, session 19).
  for s in 1 2 3; do $A train --seed $s "${PI[@]}" --config residual_limit=0.1 --config sigma_ratio=0.25 --out runs/walk-sharp-res01-seed$s; done
  $A train --seed 1 "${FAST[@]}" "${PI[@]}" --config residual_limit=0.1 --out runs/fast-pi-res01-seed1
  for s in 4 5 6; do $A train --seed $s "${PI[@]}" --config sigma_ratio=0.25 --out runs/walk-sharp-seed$s; done
  $A train --seed 2 "${FAST[@]}" "${PI[@]}" --out runs/fast-pi-seed2
  # Session 20: attempt 13, attempt 11's recipe (the fast walk: attempt 10's on seed 2) trained under a seeded
  # ~1 Hz fore-aft surge of the reference's size (surge_force; docs/fidelity.md, session 20).
  for s in 1 2 3; do $A train --seed $s "${PI[@]}" --config sigma_ratio=0.25 --randomize surge_force=0:14 --out runs/walk-sharp-surge-seed$s; done
  $A train --seed 2 "${FAST[@]}" "${PI[@]}" --randomize surge_force=0:14 --out runs/fast-pi-surge-seed2
  # The rail contact randomised: a 0-2 mm gap between the rails and the inboard upper links (rail_clearance;
  # docs/fidelity.md, session 21).
  for s in 1 2 3; do $A train --seed $s "${PI[@]}" --config sigma_ratio=0.25 --randomize rail_clearance=0:0.002 --out runs/walk-sharp-rail-seed$s; done
  $A train --seed 2 "${FAST[@]}" "${PI[@]}" --randomize rail_clearance=0:0.002 --out runs/fast-pi-rail-seed2
  # The rail contact's braking randomised: a hip that pushed on the chassis loses 0-100% of its relative
  # velocity (rail_stick), and the link friction is 0.5-1.5 (link_friction; docs/fidelity.md, session 22).
  R=(--randomize rail_stick=0:1,link_friction=0.5:1.5)
  for s in 1 2 3; do $A train --seed $s "${PI[@]}" --config sigma_ratio=0.25 "${R[@]}" --out runs/walk-sharp-stick-seed$s; done
  $A train --seed 2 "${FAST[@]}" "${PI[@]}" "${R[@]}" --out runs/fast-pi-stick-seed2
  # Session 23: attempt 16, attempt 15 on the rail contact without rapier's contact recycling and with the
  # reference's coplanar plates (docs/fidelity.md, session 23).
  FIX=(--config contact_recycling=false --config rail_clearance=0.000038)
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${PI[@]}" --config sigma_ratio=0.25 "${R[@]}" --out runs/walk-fixed-seed$s; done
  $A train --seed 2 "${FAST[@]}" "${FIX[@]}" "${PI[@]}" "${R[@]}" --out runs/fast-fixed-seed2
  # Attempt 17: attempt 16 with the rail braking engaged by a touch (rail_stick_trigger; docs/fidelity.md, session 23).
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" --config rail_stick_trigger=touch "${PI[@]}" --config sigma_ratio=0.25 "${R[@]}" --out runs/walk-touch-seed$s; done
  # Session 24: attempt 18, attempt 16 with the rail points kept as Bullet keeps them and the hips braked where they
  # turn stale, the brake's torque randomised (rail_manifold, rail_stick_trigger=stale, rail_brake_torque;
  # docs/fidelity.md, session 24).
  BUL=(--config rail_manifold=bullet --config rail_stick_trigger=stale)
  R18=(--randomize rail_stick=0:1,link_friction=0.5:1.5,rail_brake_torque=0:8)
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${PI[@]}" --config sigma_ratio=0.25 "${R18[@]}" --out runs/walk-bullet-seed$s; done
  $A train --seed 2 "${FAST[@]}" "${FIX[@]}" "${BUL[@]}" "${PI[@]}" "${R18[@]}" --out runs/fast-bullet-seed2
  # Attempt 19: attempt 18's slow walk with the brake drawn from 4-12 N m (at 8 N m the model is as hard as the
  # reference: scripts/session24/predict.py).
  R19=(--randomize rail_stick=0:1,link_friction=0.5:1.5,rail_brake_torque=4:12)
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${PI[@]}" --config sigma_ratio=0.25 "${R19[@]}" --out runs/walk-brake12-seed$s; done
  $A train --seed 2 "${FAST[@]}" "${FIX[@]}" "${BUL[@]}" "${PI[@]}" "${R19[@]}" --out runs/fast-brake12-seed2
  # Session 25: attempt 19's slow walk on fresh seeds 4-6 (does 2 of 3 seeds transferring hold?), fixed before results.
  for s in 4 5 6; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${PI[@]}" --config sigma_ratio=0.25 "${R19[@]}" --out runs/walk-brake12-seed$s; done
  # Attempt 20: attempt 19's fast walk with the depth at which a stale rail point engages drawn from 1-5 um too
  # (rail_stale_depth): 1 um matches the reference's share of forced steps in walk-s2, 5 um in the fast TG, and no one
  # depth matches both (reference/scripts/session25/rail_engaged.py, rail_approach.py; docs/fidelity.md, session 25).
  R20=(--randomize rail_stick=0:1,link_friction=0.5:1.5,rail_brake_torque=4:12,rail_stale_depth=0.000001:0.000005)
  $A train --seed 2 "${FAST[@]}" "${FIX[@]}" "${BUL[@]}" "${PI[@]}" "${R20[@]}" --out runs/fast-depth-seed2
  # Attempt 21: attempt 19's slow walk with the heading observed (yaw_observation): in the reference its episodes that
  # miss the bar end turned further (|yaw| median 1.03 rad against 0.64; reference/scripts/session25/yaw.py).
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${PI[@]}" --config yaw_observation=true --config sigma_ratio=0.25 "${R19[@]}" --out runs/walk-yaw-seed$s; done
  # Session 26: attempt 22, attempt 19's slow walk on its six seeds with the last 16 of 62 iterations averaged
  # (--average-last 16: average-policy.json). Over attempts 14-21 a run's final file transferred in 7 of 24 runs, its best
  # in 4 (reference/scripts/session26/select_check.py); the runs are attempt 19's, so their best and final files must come
  # out byte-identical to the committed ones, and the averaged file is the one new policy per seed.
  for s in 1 2 3 4 5 6; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${PI[@]}" --config sigma_ratio=0.25 "${R19[@]}" --average-last 16 --out runs/walk-avg-seed$s; done
  # Attempt 23: attempt 19 (slow walk seeds 1-3, fast walk seed 2) with the stale trigger tested where the step's narrow
  # phase saw the points (rail_stale_test=in_step), as Bullet's solver does: with the 8 N m brake the fast TG then engages
  # in 0.13 / 0.08 of physics steps (the reference pushes in 0.14 / 0.09) and stands open loop, where the after-step test
  # made it fall (reference/scripts/session25/rail_engaged.py; docs/fidelity.md, session 26).
  STEP=(--config rail_stale_test=in_step)
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" --config sigma_ratio=0.25 "${R19[@]}" --out runs/walk-instep-seed$s; done
  $A train --seed 2 "${FAST[@]}" "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${R19[@]}" --out runs/fast-instep-seed2
  # Session 27: attempts 24 and 25, attempt 23's slow walk with the in-step test run part of a physics step ahead
  # (rail_stale_lead). With the 8 N m brake walk-s2's back inboard hips engage in 0.12 / 0.19 of physics steps at lead 0
  # (in_step), 0.30 / 0.27 at 0.5 and 0.39 / 0.33 at 1 (the after-step test), where the reference pushes in 0.33 / 0.23
  # (reference/scripts/session25/rail_engaged.py --set rail_stale_lead=L; docs/fidelity.md, session 27). Attempt 24 draws
  # the lead per episode from 0-1, spanning the reference's share; attempt 25 fixes it at 0.5, where walk-s2 matches it.
  R24=(--randomize rail_stick=0:1,link_friction=0.5:1.5,rail_brake_torque=4:12,rail_stale_lead=0:1)
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-lead-seed$s; done
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" --config rail_stale_lead=0.5 "${PI[@]}" --config sigma_ratio=0.25 "${R19[@]}" --out runs/walk-lead05-seed$s; done
  # Attempt 24's recipe on fresh seeds 4-6 (attempt 19's transferred 4 of its 6 seeds), and its fast walk on seed 2
  # (the fast TG falls open loop at every lead above 0; attempt 23's, at lead 0, stays up there), fixed before results.
  for s in 4 5 6; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-lead-seed$s; done
  $A train --seed 2 "${FAST[@]}" "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${R24[@]}" --out runs/fast-lead-seed2
  # Session 28: attempt 26, attempt 24 with the paper's randomisation of what the model cannot pin down added (friction,
  # body mass, motor strength, latency, IMU noise, ground-contact softness) at half of session 4's widths (attempt 9's
  # full widths, before the PI speed loop, learnt worse here and made the speed depend on the draw). Seeds 1-4, fixed in
  # this file before their results.
  R26=(--randomize rail_stick=0:1,link_friction=0.5:1.5,rail_brake_torque=4:12,rail_stale_lead=0:1,friction=0.85:1.15,mass_scale=0.925:1.075,motor_strength=0.9:1.1,latency=0:0.01,imu_noise=0:0.01,ground_contact_frequency=65:95)
  for s in 1 2 3 4; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" --config sigma_ratio=0.25 "${R26[@]}" --out runs/walk-spec-seed$s; done
  # Attempt 27: attempt 26 without the latency and IMU-noise ranges. Both the nominal model here and the reference have
  # latency 0 and no IMU noise, the low edge of attempt 26's ranges (where its policies did worst here); the four physical
  # keys (friction, body mass, motor strength, ground-contact softness) keep the nominal model inside their ranges.
  # Seeds 1-4, fixed in this file before their results (docs/fidelity.md, session 28).
  R27=(--randomize rail_stick=0:1,link_friction=0.5:1.5,rail_brake_torque=4:12,rail_stale_lead=0:1,friction=0.85:1.15,mass_scale=0.925:1.075,motor_strength=0.9:1.1,ground_contact_frequency=65:95)
  for s in 1 2 3 4; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" --config sigma_ratio=0.25 "${R27[@]}" --out runs/walk-phys-seed$s; done
  # Session 29: attempt 28, attempt 24 with the heading observed (yaw_observation) and paid for (heading_cost=0.05 per
  # rad of |yaw| per control step, a training term). Here a turned policy keeps its world-x speed because the PI speed
  # loop makes it walk faster along its heading (reference/scripts/session29/heading_course.py: walk-brake12-seed1's
  # best file at -0.8 rad of yaw makes 0.39 of 0.40 m/s along x), so the paper's reward never asks it to hold its
  # course; the two simulators steer alike under the same open-loop stride asymmetry on the walk TG
  # (reference/scripts/session29/steer.py: -13.3 and -12.3 rad per unit). Seeds 1-4, fixed in this file before their
  # results (docs/fidelity.md, session 29).
  HEAD=(--config yaw_observation=true --config heading_cost=0.05)
  for s in 1 2 3 4; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-head-seed$s; done
  # Attempt 28 on seeds 5 and 6 (attempt 24 and attempt 19 each transferred four of six), fixed before their results.
  for s in 5 6; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-head-seed$s; done
  # Attempt 28 with twice the budget (2,000 rollouts), seeds 1-3: session 28 left a wider budget untried, and attempt
  # 28's seed 1 learnt slowest here (10 of 62 evaluations met the bar). Session 29 ran it as `train --resume
  # --max-rollouts 2000` on copies of the 1,000-rollout run folders, which goes on exactly as this line does (tested:
  # a_finished_run_given_a_larger_budget_goes_on_as_one_started_with_it). Fixed before its results.
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R24[@]}" --max-rollouts 2000 --out runs/walk-head2k-seed$s; done
  # Session 30: attempt 29, attempt 28 with a constant yaw torque on the chassis drawn per episode from -1 to 1 N m
  # (yaw_torque, a training disturbance). Attempt 28's policies hold their heading here and not there, and here they
  # hold it against this model's own drift only: run with yaw_torque = +-0.75 N m, seed 2's best file (which transfers)
  # ends at +2.52 / -1.69 rad and misses the bar (0.204 / 0.149 m/s), seed 1's best at -1.35 rad (0.136). Each
  # simulator drifts its own way (here -1.7 rad in 25 s, there +0.6); a torque of either sign asks for a course held
  # against a drift of either sign, which the two simulators answer alike (steer.py). On this model, open loop, 1 N m
  # turns the walk TG by 1.4 rad in 25 s. Seeds 1-4, fixed in this file before their results (docs/fidelity.md,
  # session 30).
  R29=(--randomize rail_stick=0:1,link_friction=0.5:1.5,rail_brake_torque=4:12,rail_stale_lead=0:1,yaw_torque=-1:1)
  for s in 1 2 3 4; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R29[@]}" --out runs/walk-yawtq-seed$s; done
  # Attempt 29 on seeds 5 and 6 (as attempt 28 was), and attempt 29 with 2,000 rollouts on seeds 1-3 (as attempt 28
  # was; attempt 29's seed 3 did not meet the bar here within 1,000). Both fixed in this file before their results;
  # the 2,000-rollout runs are run as `train --resume --max-rollouts 2000` on copies of the 1,000-rollout run folders,
  # which goes on exactly as this line does.
  for s in 5 6; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R29[@]}" --out runs/walk-yawtq-seed$s; done
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R29[@]}" --max-rollouts 2000 --out runs/walk-yawtq2k-seed$s; done
  # A chooser tested on fresh seeds: attempt 28 (the best recipe) on seeds 7 and 8; of each run's best and final file
  # take the one that meets the bar here in more of the six episodes of reference/scripts/session30/yaw_robust.py
  # (yaw_torque -0.75 and +0.75 N m on episode seeds 1000003, 1, 2, randomisation dropped), ties to the lower worst
  # error here under the torques; the prediction is that the chosen file transfers (3 of 3 episodes there). Sessions 24-30's files: 8 of
  # 11 that meet the bar in all six torque episodes transfer, 8 of 27 others. Fixed before the runs (session 30).
  for s in 7 8; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-head-seed$s; done
  # Session 31: attempt 30, attempt 29 with half its torque range (yaw_torque drawn from -0.5 to 0.5 N m). Attempt 29
  # (-1 to 1) made seed 1 transfer for the first time in the heading attempts but cost learning speed here (seed 3 did
  # not learn in 1,000 rollouts) and falls there (10 of 36 episodes); open loop, 0.5 N m turns the walk TG by under 0.3
  # rad in 25 s, 1 N m by 1.4 rad. The question: does a torque the walk can hold with little effort keep attempt 29's
  # seed-1 gain without its cost? Seeds 1-4, fixed in this file before their results (docs/fidelity.md, session 31).
  R30=(--randomize rail_stick=0:1,link_friction=0.5:1.5,rail_brake_torque=4:12,rail_stale_lead=0:1,yaw_torque=-0.5:0.5)
  for s in 1 2 3 4; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R30[@]}" --out runs/walk-yawtq05-seed$s; done
  # Attempt 30 on seeds 5 and 6 as well (attempts 28 and 29 were run on six seeds), started before any result of
  # seeds 1-4 was read.
  for s in 5 6; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R30[@]}" --out runs/walk-yawtq05-seed$s; done
  # Attempt 28 (the best recipe: six of eight seeds transfer) on seeds 9 and 10, to measure its rate on more seeds;
  # each seed counts as transferring if its best or its final file meets the bar in 3 of 3 episodes there, as before.
  # Fixed before the runs (session 31), after attempt 30's results.
  for s in 9 10; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-head-seed$s; done
  # (Session 31 stopped these two runs after 6 of their 62 iterations, with no evaluation result read, and finished them
  # the same session with `pmtg-ars train --resume --out runs/walk-head-seed9` (and 10), which goes on bit for bit.)
  # Attempt 31: attempt 28 with three times its heading cost (heading_cost=0.15). Over the slow-walk episodes that fall
  # in neither simulator, the median excess of the speed error there over here was +0.044 m/s for attempt 24, +0.018 for
  # attempt 28 (the heading observed and paid at 0.05), +0.029 / +0.034 with a yaw torque in training (attempts 29, 30;
  # reference/scripts/session31/excess.py). The question: does paying more for the heading take more of it away?
  # Seeds 1-3, fixed in this file before their results (session 31).
  HEAD3=(--config yaw_observation=true --config heading_cost=0.15)
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD3[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-head15-seed$s; done
  # Session 32: attempt 32, attempt 28 with two fifths of its heading cost (heading_cost=0.02). Over heading costs 0
  # (attempt 24), 0.05 (28) and 0.15 (31) the reference's excess speed error was +0.044, +0.018 and +0.081 m/s
  # (reference/scripts/session31/excess.py) and the seeds transferring 3 of 4, 6 of 10 and 0 of 3: the cost helps,
  # then hurts. The question: is the best cost below 0.05? Seeds 1-3, fixed in this file before their results (session 32).
  HEAD02=(--config yaw_observation=true --config heading_cost=0.02)
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD02[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-head02-seed$s; done
  # Attempt 32 on seeds 4-6, to measure its rate on more seeds (session 32's seeds.py: at three seeds the recipes cannot
  # be told apart). Fixed in this file before their runs (session 32), after seeds 1-3's results.
  for s in 4 5 6; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD02[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-head02-seed$s; done
  # Attempt 33: attempt 28 with a stride asymmetry drawn per episode from -0.2 to 0.2 (stride_asymmetry, a training
  # disturbance: each left leg's commanded swing times 1 + k, each right leg's times 1 - k). Attempt 28's misses there
  # are heading drifts its policies never met here; a chassis yaw torque in training (attempts 29, 30) held the heading
  # there better but raised the speed error, and the reference has no such torque. A skewed stride turns the slow walk's
  # TG alike in both simulators on the recipe's model (reference/scripts/session29/steer.py walk-s2 with the recipe's
  # keys: -3.47 rad per unit k here, -3.35 there; docs/fidelity/session32/steer-recipe.txt); at k = +-0.2 the TG alone
  # turns -1.7 / +1.1 rad in 25 s (reference/scripts/session32/stride.py), the size of the drifts seen there. Seeds 1-3,
  # fixed in this file before their results (session 32).
  R33=(--randomize rail_stick=0:1,link_friction=0.5:1.5,rail_brake_torque=4:12,rail_stale_lead=0:1,stride_asymmetry=-0.2:0.2)
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R33[@]}" --out runs/walk-stride-seed$s; done
  # Attempt 33 on seeds 4-6, to measure its rate on more seeds (a seed transfers if its best or final file meets the bar
  # in 3 of 3 episodes there). Fixed in this file before their runs (session 32), after seeds 1-3's results.
  for s in 4 5 6; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" --config sigma_ratio=0.25 "${R33[@]}" --out runs/walk-stride-seed$s; done
  # Session 33: attempt 34, attempt 28 with the slow walk's TG moved to where both simulators walk alike. The same leg
  # commands replayed in both (reference/scripts/session33/gain.py: the TG alone, open loop, 15 s, three perturbed runs
  # per case) give the reference 0.55-0.62 of this model's speed at walk-s2's nominal point (2.69 Hz, amplitude 0.325),
  # 0.76-0.85 at amplitude 0.325-0.45 and 2.3 Hz, and 0.95-1.08 at amplitude 0.5 (2.3-2.69 Hz), on the nominal model
  # and at R24's centre alike; at 2.3 Hz, amplitude 0.5, the TG alone walks 0.39-0.41 m/s here and 0.42-0.44 there, the
  # hold's target. The gap at small amplitude is the rail contact's (self-collision off in both: 0.91-0.94). The
  # question: does a policy trained around that point transfer more often? Seeds 1-3, fixed in this file before their
  # results (session 33).
  OP=(--config tg_nominal_frequency=2.3 --config tg_nominal_amplitude=0.5)
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" "${OP[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-op-seed$s; done
  # Attempt 35: attempt 28 with the TG height held within 0.05 rad of its nominal (tg_height_band, new). Of the three TG
  # parameters a policy moves, the height is the one whose open-loop effect on the slow walk's speed the two simulators
  # share least (session 33, reference/scripts/session33/gain.py at 2.3 Hz, amplitude 0.5: the reference goes 0.58 of
  # this model's speed 0.22 rad above the nominal height and 1.53 times it 0.13 rad below), and attempt 28's policies
  # move it -0.24 to +0.26 rad from the nominal over the hold. The question: does a policy that cannot lean on the height transfer
  # more often? Seeds 1-3, fixed in this file before their results (session 33).
  BAND=(--config tg_height_band=0.05)
  for s in 1 2 3; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" "${BAND[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-band-seed$s; done
  # Attempt 35 on seeds 4-6, to measure its rate on more seeds (seeds 1-3: seed 2 transfers, 1 and 3 meet the bar in 2 of
  # 3 episodes there, no fall). Fixed in this file before their runs (session 33), after seeds 1-3's results. Session 33
  # started seed 4 beside the fresh-clone test script and stopped it after one iteration (no evaluation read; the run
  # is deterministic, so a rerun is the same run): all three are left for the next session.
  for s in 4 5 6; do $A train --seed $s "${FIX[@]}" "${BUL[@]}" "${STEP[@]}" "${PI[@]}" "${HEAD[@]}" "${BAND[@]}" --config sigma_ratio=0.25 "${R24[@]}" --out runs/walk-band-seed$s; done
fi

if [ "$what" = ppo ] || [ "$what" = all ]; then
  $PY -m pmtg_train figure-eight --steps 600000 --seeds 0,1,2 --out runs/ppo-figure-eight --quiet
  # Session 11: the pmtg controller with the tuned defaults (PPO_DEFAULTS["minitaur"]:
  # VecNormalize, linear lr decay, gSDE), the optimised walk TG and the sharper
  # speed reward; an evaluation every 50,000 steps, the best kept in best/.
  # Vanilla PPO (reactive) with the same settings and budget. Session 13 re-ran
  # them (the same training, bit for bit) for the learning-curve episode's
  # return in the default reward (REWARD_ONLY_KEYS), one controller per process.
  $PY -m pmtg_train minitaur --controllers pmtg,reactive --steps 1500000 --seeds 0,1,2 --eval-every 50000 \
    --config-file docs/results/tg-walk/tg.toml --config sigma_ratio=0.25 --out runs/ppo-minitaur-s13 --quiet
fi

if [ "$what" = figures ] || [ "$what" = all ]; then
  R=docs/results
  bash docs/results/collect.sh
  # Robustness: the final slow-walk policies on five more pushed episodes.
  for p in walk-pmtg walk-vanilla; do
    for seed in 1 2 3 4 5; do
      $A eval --policy $R/minitaur-$p.policy.json --seed $seed --out runs/eval-$p-seed$seed 2>&1 | tail -1
    done
  done
  mkdir -p $R/ppo-figure-eight $R/ppo-minitaur
  for d in runs/ppo-figure-eight/*/; do
    dest=$R/ppo-figure-eight/$(basename "$d")
    mkdir -p "$dest"; cp "$d"/curve.csv "$d"/summary.json "$dest"/
  done
  cp runs/ppo-figure-eight/summary.md $R/ppo-figure-eight/summary.md
  $PY -m pmtg_train plot runs/ppo-figure-eight --out $R/ppo-figure-eight-curves.png \
    --title "Figure-eight: PPO learning curves (median, min-max, 3 seeds)"
  # The Minitaur (session 11): each run's best evaluation as model.zip with its
  # VecNormalize statistics, the final one beside it, and the curves.
  for d in runs/ppo-minitaur-s13/*/; do
    dest=$R/ppo-minitaur/$(basename "$d")
    mkdir -p "$dest"
    cp "$d"/curve.csv "$d"/eval.csv "$d"/summary.json "$dest"/
    cp "$d"/best/model.zip "$d"/best/vecnormalize.pkl "$dest"/
    cp "$d"/model.zip "$dest"/final-model.zip; cp "$d"/vecnormalize.pkl "$dest"/final-vecnormalize.pkl
  done
  cp runs/ppo-minitaur-s13/summary.md $R/ppo-minitaur/summary.md
  # The four learners on one chart: speed error, and the return in the default
  # reward (the paper's figure), against env steps and rollouts' worth of them.
  for m in speed_error return; do
    out=$R/ppo-minitaur-learners.png; [ $m = return ] && out=$R/ppo-minitaur-learners-return.png
    $PY -m pmtg_train plot-learners --metric $m --out $out \
      --series "PMTG + PPO=ppo:$(ls -d $R/ppo-minitaur/pmtg-seed* | paste -sd,)" \
      --series "Vanilla PPO=ppo:$(ls -d $R/ppo-minitaur/reactive-seed* | paste -sd,)" \
      --series "PMTG + ARS=ars:$R/minitaur-walk-pmtg-tg25-seed1.csv,$R/minitaur-walk-pmtg-tg25-seed2.csv,$R/minitaur-walk-pmtg-tg25-seed3.csv" \
      --series "Vanilla ARS=ars:$R/minitaur-walk-vanilla-seed1.csv,$R/minitaur-walk-vanilla-seed2.csv,$R/minitaur-walk-vanilla-seed3.csv"
  done
fi
