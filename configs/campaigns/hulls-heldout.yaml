description: >-
  Hulls over orders of magnitude (issue 15): the yaw time constant T of the true hull drawn log-uniformly
  from 0.3 s (a small fast USV) to 100 s (a Mariner-class ship), with K, alpha, the steering gear, the control
  and integration rates, the run length, the sea and the yaw-rate noise following T along the line through
  the two bundled hulls lanxin and mariner (scatter a factor 2 either way), and the autopilot told the true hull
  (nominal: true, Delta = 0), so every preset is scaled to each condition's model by the relative-gain rule
  (usv_mav/autopilot/scaling.py, docs/hulls.md). Held-out set (nothing tuned may read it): run seeds in
  [2^30, 2^31), its own condition stream (role heldout); the same ranges as hulls-train.yaml, disjoint from it.

  How each range follows T (value = draw * (T / 1 s)^exponent, `follows`; edge units):
  * Nomoto's nondimensional constants K' = K L/U and T' = T U/L (Nomoto, Taguchi, Honda & Hirano 1957, "On the
    steering qualities of ships", Int. Shipbuilding Progress 4(35); Fossen 2011, Handbook of Marine Craft
    Hydrodynamics and Motion Control, Wiley, sec. 7.2, with Norrbin's cubic term, eq. (1) here) are not the same
    for a USV and a ship: T' is 0.17 for lanxin (L/U 3.5 s) and 5.1 for the Mariner (L/U 20.9 s, Chislett and
    Stroem-Tejsen 1965 as in MSS mariner.m; configs/vehicles/mariner.yaml), so L/U grows about as T^0.35, not
    as T. Pure similarity (K ~ 1/T, alpha ~ T^2: a hull 50x slower turning 50x slower) would give a 100 s hull
    that turns at 0.08 deg/s at full rudder (a tactical diameter of tens of lengths): not a ship. Hence
    K = c_K T^-0.15 1/s and alpha = c_a T^1.85 s^2/rad^2, the exponents of the line through lanxin (T 0.6 s,
    K 0.4 1/s, alpha 1.0) and the Mariner (107.2 s, 0.185 1/s, 15100), which give c_K = 0.37 and c_a = 2.6 for
    both; c_K in [0.185, 0.74] and c_a in [1.3, 5.2]. The steady full-rudder turn on the line then goes from
    about 15 deg/s (0.3 s; 26 at the fast corner) to about 1.1 deg/s (100 s), and the rudder's yaw acceleration
    K u_M / T as T^-1.15. The Otter (K 2.11, alpha 32 at 1 s: differential thrust) lies outside this line.
  * Steering gear: rate c T^-1/3 deg/s with c in [10.8, 33.7] (12.8-40 deg/s at lanxin's T, realistic's 20;
    2.32-7.3 deg/s at 100 s: SOLAS II-1 reg. 29.3.2 requires 35 deg to 30 deg the other side in 28 s, i.e.
    >= 2.32 deg/s, and the Mariner model has 5 deg/s); lag c T^1/3 s with c in [0.06, 0.36] (0.05-0.3 s at
    lanxin's T as `train`, 0.28-1.7 s at 100 s, the Mariner's 1 s). No published law: the exponent 1/3 is the
    interpolation between these two ends (rate 20 -> 5 deg/s and lag 0.1 -> 1 s over T 0.6 -> 107 s give
    -0.27 and +0.44).
  * ATTITUDE and control rate: {8.4, 16.9, 21.1, 42.2} T^-1/3 Hz (train's 10, 20, 25, 50 Hz at lanxin's T;
    1.8-9 Hz at 100 s, as a ship autopilot runs); the plant's RK4 step 0.00119 T^1/3 s (realistic's 1 ms at
    lanxin's T), 1/50 of the shortest lag.
  * Run length 140.6 T^2/3 s (100 s at lanxin's T, 63 s at 0.3 s, 3030 s at 100 s): in step with the scaling
    rule's time scale tau (0.6 s lanxin, 17 s Mariner: about T^0.64), as tools/hulls.py stretches its runs;
    the limit-cycle window is the last 40 % of the calm run (campaign runner).
  * Sea: sea_scale c T^-1.15 with c in [0, 1.67] (0-3 x realistic's sea at lanxin's T): the disturbance's
    yaw acceleration in the same proportion to the rudder's (K u_M / T) on every hull. Gust correlation time
    and wave frequency are the sea's, not the hull's: not scaled.
  * Yaw-rate noise c T^-0.47 deg/s, c in [0, 0.47] (0-0.6 deg/s at lanxin's T as `train`, 0-0.054 deg/s at
    100 s): in proportion to the hull's turn rates. Heading noise (an angle) and the transport delay are not
    scaled.
role: heldout
seed: 40
conditions: 1000
base: realistic
nominal: true
controllers: [vbac-paper, vbac, vbac-tuned, pid-paper, pid-tuned, cascade, cascade-tuned, adrc, adrc-tuned]
reference: cascade-defaults
vary:
  run.seed: {int: [1073741824, 2147483647]}
  course_change_deg: {uniform: [5.0, 90.0], signed: true}
  vehicle.T_s: {loguniform: [0.3, 100.0]}
  vehicle.K_per_s: {loguniform: [0.185, 0.74], follows: {vehicle.T_s: -0.15}}
  vehicle.alpha_s2_rad2: {loguniform: [1.3, 5.2], follows: {vehicle.T_s: 1.85}}
  plant.delta: {choice: [0.0]}
  plant.rudder_rate_max_deg_s: {uniform: [10.8, 33.7], follows: {vehicle.T_s: -0.3333}}
  plant.rudder_lag_s: {uniform: [0.06, 0.36], follows: {vehicle.T_s: 0.3333}}
  plant.plant_dt_s: {choice: [0.00119], follows: {vehicle.T_s: 0.3333}}
  plant.sensor_delay_s: {uniform: [0.0, 0.05]}
  plant.heading_noise_deg: {uniform: [0.0, 0.2]}
  plant.yaw_rate_noise_deg_s: {uniform: [0.0, 0.47], follows: {vehicle.T_s: -0.47}}
  run.control_rate_hz: {choice: [8.4, 16.9, 21.1, 42.2], follows: {vehicle.T_s: -0.3333}}
  run.duration_s: {choice: [140.6], follows: {vehicle.T_s: 0.6667}}
  sea_scale: {uniform: [0.0, 1.67], follows: {vehicle.T_s: -1.15}}
  disturbance.gm_tau_s: {uniform: [5.0, 40.0]}
  disturbance.wave_omega_rad_s: {uniform: [0.6, 1.8]}
