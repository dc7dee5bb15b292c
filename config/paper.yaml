# Paper preset: Veselov & Sinicyn (2021), Table 1, plus every value the paper does not give.
# Tags: [Table 1] as printed; [recovered] derived from a printed result; [reconstructed] our choice
# (docs/model.md, "Reconstructed values", says which results depend on each).
# Corners (Table 1 order): 1 fr (x 1.0, y -0.6), 2 fl (1.0, 0.8), 3 rl (-1.4, 0.8), 4 rr (-1.4, -0.6).
/**:
  ros__parameters:
    control_rate_hz: 1000.0            # [reconstructed] control period 1 ms, also the road noise sample time
    vehicle:
      body_mass: 1750.5                # M [kg], Table 1
      roll_inertia: 550.0              # I_x [kg m^2], Table 1 (roll about x, see docs/model.md)
      pitch_inertia: 1848.0            # I_y [kg m^2], Table 1
      gravity: 9.81                    # g [m/s^2], [reconstructed] not in Table 1
      corner_x: [1.0, 1.0, -1.4, -1.4] # x_i [m], Table 1
      corner_y: [-0.6, 0.8, 0.8, -0.6] # y_i [m], Table 1
      wheel_mass: 50.0                 # m_i [kg], Table 1
    strut:
      arm_l1: 0.2                      # l1 [m], Table 1
      arm_l2: 0.2                      # l2 [m], Table 1
      stroke_max: 0.04                 # s_c,max [m], Table 1
      piston_area: 1.256e-3            # A_c [m^2], Table 1
      dead_volume: 72.83e-6            # V0 [m^3], Table 1
      bulk_modulus: 2.0e9              # beta [Pa], Table 1
      cavitation_pressure: 3.0e3       # p_v [Pa] absolute, [reconstructed] the oil column separates below (vapour, gas release)
      viscous_friction: 0.35           # eta [N s/m], [reconstructed] Table 1's unused "nu = 0.35" read as eta
      transmission: paper              # G of eq. 3 ("paper") or the virtual-work ratio dl3/ddz ("virtual_work"), [reconstructed]
    orifice:
      discharge_coefficient: 0.7       # c, Table 1
      area: 2.0e-9                     # A [m^2], Table 1
      oil_density: 870.0               # rho [kg/m^3], Table 1
      transition_pressure: 1.0e7       # p_cr [Pa], [recovered] reproduces eq. 28's slow eigenvalue -1.45271e-7
    accumulator:
      volume: 0.4                      # V_T [m^3], Table 1 read as 0.4 m^3 (reproduces eq. 28)
      precharge: [4.5e6, 4.5e6, 4.5e6, 4.5e6]  # p_pr [Pa], Table 1; above static pressure at corners 3 and 4 (warned)
      adiabatic_index: 1.4             # k [-], [reconstructed] diatomic gas, not in Table 1
    tyre:
      width: 0.175                     # W [m], Table 1
      radius: 0.295                    # r_n [m], Table 1
      pressure: 130.0e3                # p_n [Pa], Table 1
      volume: 0.03288                  # V_n [m^3], Table 1
      damping: 1000.0                  # b [N s/m], Table 1
    bump_stop:
      stiffness: 2.0e6                 # [N/m] along the cylinder beyond |s_c| = s_c,max, [reconstructed]
      damping: 2.0e4                   # [N s/m] while in contact, [reconstructed]
    hysteresis:
      mu1: 0.8                         # Bouc-Wen elastic share, [reconstructed] mu1 + mu2 = 1
      mu2: 0.2                         # Bouc-Wen hysteretic share, [reconstructed]
      gamma: 1.0e-3                    # [1/N^n], [reconstructed] with alpha: h_max = 500 N, loop width about 200 N
      alpha: 1.0e-3                    # [1/N^n], [reconstructed]
      exponent: 1.0                    # n [-], [reconstructed]
    valve:
      max_flow: 1.0e-3                 # u_max [m^3/s] (60 L/min servo valve), [reconstructed]
      dead_zone_left: -0.002           # b_l as a fraction of u_max, [reconstructed] near-zero-lap servo valve overlap
      dead_zone_right: 0.002           # b_r as a fraction of u_max, [reconstructed]
      dead_zone_slope: 1.0             # m_dz [-], [reconstructed]
plant:
  ros__parameters:
    substeps: 3                  # RK4 substeps per control period, chosen on evidence (bench/integrator_choice.py)
road_generator:
  ros__parameters:
    kind: paper                        # paper | iso8608 | event
    seed: 1                            # one seed, one road
    power: 1.0e-2                      # P [W], the paper's noise power (two-sided PSD height of xi)
    gain: 5.0e-5                       # k_road [m], [reconstructed] largest round gain on which the paper car at P = 1 keeps its oil columns and RK4 x3 follows Radau within 1e-2 (1e-4 cavitates; bench/road_gain_accuracy.py, docs/model.md "The road gain")
    cutoff_hz: 30.0                    # f [Hz], eq. 29
    iso_class: C                       # ISO 8608 class A..H
    speed: 20.0                        # [m/s] vehicle speed for ISO 8608 and events
    track_coherence_length: 5.0        # [m] left/right coherence length of ISO 8608 tracks, [reconstructed]
    event: bump                        # bump | pothole | step | sine_sweep
    event_height: 0.05                 # [m] bump height, pothole depth (positive), step height, sweep amplitude
    event_length: 0.5                  # [m] bump and pothole length along the road
    event_start: 1.0                   # [s] time the front axle reaches the event (sweep start)
    sweep_start_hz: 0.5                # [Hz] sine sweep start frequency
    sweep_end_hz: 20.0                 # [Hz] sine sweep end frequency
    sweep_time: 9.0                    # [s] sine sweep from start to end frequency (then held): the rest of a default 10 s run
metrics:
  ros__parameters:
    warmup: 0.5                        # [s] skipped before every metric
body_controller:
  ros__parameters:
    lambda1: 10.0  # [1/s] heave damping lambda1 of psi_z'' + lambda1 psi_z' + lambda2 psi_z = 0 (Table 1), Table 1
    lambda2: 25.0  # [1/s^2] heave stiffness lambda2 (Table 1), Table 1
    lambda3: 10.0  # [1/s] pitch damping lambda3 (Table 1), Table 1
    lambda4: 25.0  # [1/s^2] pitch stiffness lambda4 (Table 1), Table 1
    lambda5: 10.0  # [1/s] roll damping lambda5 (Table 1), Table 1
    lambda6: 25.0  # [1/s^2] roll stiffness lambda6 (Table 1), Table 1
    heave_ref: 0.0  # [m] body height reference z_ref (the paper's z_r), z up, Table 1
    roll_ref: 0.0  # [rad] roll reference theta_ref, left side up, Table 1
    pitch_ref: 0.0  # [rad] pitch reference phi_ref, front up (paper's sign), Table 1
    heave_reference: absolute  # [-] what the heave law holds at heave_ref: the body's absolute height (absolute, the paper's eq. 19) or its height above the road from the strokes (ground) [reconstructed]; ground needs the strokes, which the graph's body node does not receive
    rate_source: imu  # [-] where F_r' comes from: analytic from the measured body accelerations (imu) or a low-pass filtered difference of F_r (difference)
    rate_filter_time: 0.005  # [s] time constant of the low-pass on the differenced F_r (rate_source = difference only); 0 = raw difference
    skyhook:
      damping_ratio: 0.4  # [-] skyhook damping ratio zeta on each body mode of the passive springs (c = 2 zeta omega sqrt(I J), see docs/controllers.md); 0.4 on the springs' 0.3
      heave_frequency: 1.3  # [Hz] body heave frequency on the passive springs the gains are tuned on; roll and pitch follow from the load split and inertias (keep equal to strut_controller.skyhook.spring_frequency)
strut_controller:
  ros__parameters:
    barrier_gain: 90.0  # [N] stroke barrier gain a of psi = F^_s - F_r + a tan(pi s_c / (2 s_c,max)) [reconstructed: reproduces eq. 27]
    time_constant: 0.01  # [s] convergence time constant T_L of T_L psi' + psi = 0 (eq. 18) [reconstructed]; at least one control period
    barrier_clip: 0.98  # [-] fraction of s_c,max beyond which the tangent barrier continues as a straight line
    switching_gain: 0.0  # [N/s] boundary-layer switching gain K of T_L psi' + psi = -T_L K sat(psi / Phi); 0 = off (the paper's continuous eq. 18)
    boundary_layer: 100.0  # [N] boundary-layer width Phi of the switching term
    stroke_rate_prediction: half_period  # [-] stroke rate used for the held command: the measured one (none) or its extrapolation to the middle of the coming control period, s_c' + (s_c'(k) - s_c'(k-1)) / 2 (half_period) [reconstructed, digital implementation]
    held_command: exact  # [-] how u is derived: the pressure change over the held control period with the orifice and accumulator linearised at the measured state (exact), or the printed continuous law at the sample (continuous) [reconstructed, digital implementation]
    skyhook:
      spring_frequency: 1.3  # [Hz] body heave frequency the passive springs give: each corner's spring, in series with its tyre, carries its share of the body at this frequency [reconstructed: a passenger car's]
      spring_damping_ratio: 0.3  # [-] damping ratio the passive dampers give each corner's share of the body through its tyre, c = 2 zeta m omega (k_w / k_ride)^2 at the wheel
    adaptive:
      gain_time: 0.5  # [s] adaptation time constant T_1 of the actuator gain estimate theta1
      offset_time: 0.05  # [s] adaptation time constant T_2 of the actuator offset estimate theta2
      leakage: 0.1  # [1/s] sigma-modification rate sigma pulling the estimates towards (theta1_0, 0)
      nominal_gain: 1.0  # [-] nominal actuator gain theta1_0 (F_s = F^_s for the ideal actuator)
      gain_min: 0.2  # [-] projection: lower bound of theta1 (keeps it positive)
      gain_max: 5.0  # [-] projection: upper bound of theta1
      offset_max: 5000.0  # [N] projection: bound of abs(theta2)
      force_scale: 5000.0  # [N] force scale F_n normalising the regressor
