# Gait plan: step length, stride time, contact schedule and foot placements of one jogging (or walking) stride.
#
# Read by jog_prediction/gait/plan.py; docs/gait.md explains the equations and the choices. Every number says where
# it comes from; "assumption" marks a modelling choice with its reasoning, not a measured value.
# Units: SI (m, s, m/s) unless the key says otherwise; "_fraction" keys are fractions of the stride time, "_H" keys
# fractions of stature, stance sub-phase boundaries fractions of one foot's stance time.

defaults:
  gait: jog
  formulation: stride        # "stride" (thesis ch. 4/5, T = 2 L / v) | "step" (thesis ch. 3, T = L / v)
  speed_mps: 2.0             # thesis sec. 3.1.2 / 4.1.2
  skill_level: 0.0           # eq. 3.1 / 4.1 "level": -0.001 (poor) .. +0.001 (skilled)
  path: straight
  marker_xy_m: [10.0, 0.0]   # assumption: the thesis gives no marker distance; one stride needs only its direction
  source: "thesis sec. 3.1.1-3.1.2, 4.1.1-4.1.2 (v = 2 m/s, jog toward a marker); marker distance: assumption"

curve:
  # The clockwise / counter-clockwise paths of thesis ch. 5 (docs/gait.md, "Curved paths"): the feet's path points
  # one chord L apart on a circle of radius R, foot yaw theta = 2 asin(L / 2R) per step (eq. 5.1-5.2), foot points
  # by eq. 5.3-5.4, stride time T = 2 R theta / v (the centreline's arc). At R = 1.5 m the equations give
  # theta = 21.13 deg and 1.1063 m per stride for the thesis's L = 0.55 m (T = 0.553 s at 2 m/s), 26.89 deg and
  # 1.4077 m for eq. 4.1's L = 0.6974 m (T = 0.704 s); the thesis states "approximately 30 degrees" and 1.6 m
  # (T = 0.8 s), which do not follow from its R and L. We keep what the equations give.
  radius_m: 1.5
  radius_source: >-
    thesis sec. 5.1.1.2 / 5.2.1.2: radius of the curved path R = 1.5 m (with v = 2 m/s and an initial step length
    L = 0.55 m, which here is a task input, step_length_m, not the default: the default stays eq. 4.1)
  # Which foot point stands on the circle (the origin of the foot's local frame in eq. 5.3 / 5.4, where the
  # foot's yaw pivots): heel | midfoot | toe.
  foot_point: midfoot
  foot_point_source: >-
    thesis sec. 5.1.1.2: "the heel, mid-foot or the toe can be constrained"; it does not say which it used.
    midfoot: assumption, the one point loaded through the whole jogging stance (gaits.jog.stance: the fore-foot
    strike lands on ball and toe, the heel only in mid-stance), and between heel and toe, so neither strays far
    from the circle.

step_length:
  # Bruderlin & Calvert (1996) running step length, thesis eq. 3.1 / 4.1:
  #   L = intercept_m + (slope + level) * v_m_per_min * sqrt(H / reference_stature_m)
  # with v in m/min (NOT m/s). At 2 m/s, H = 1.8 m, level 0: L = 0.1394 + 0.00465 * 120 = 0.6974 m.
  intercept_m: 0.1394
  slope_m_per_m_per_min: 0.00465
  reference_stature_m: 1.8
  source: >-
    Bruderlin A, Calvert T (1996) Knowledge-driven, interactive animation of human running, Graphics Interface '96;
    thesis eq. 3.1 / 4.1

limits:
  speed_mps:
    # Upper bounds of the speeds the gait models are meant for (the lower bound is > 0).
    jog: 3.0
    walk: 2.5
    source: >-
      jog: the thesis's jogging is 1.8-2.7 m/s (ch. 1.2) and its scope is running below 3 m/s; above that running has a
      flight phase, which our jogging schedule (double support, no flight) does not model. walk: assumption, about the
      fastest non-competitive walking; the thesis's own walking baseline runs at 2 m/s (sec. 4.2).
  skill_level: [-0.001, 0.001]
  skill_level_source: "thesis eq. 3.1: level ranges from -0.001 (poor) to 0.001 (skilled)"
  stature_m: [1.0, 2.5]
  stature_m_source: >-
    assumption: adult statures; de Leva's scaling (config/model_geometry.yaml) is an extrapolation beyond
  step_length_H: [0.1, 0.65]
  step_length_H_source: >-
    assumption: with both feet on the ground at foot strike the step cannot exceed what the legs straddle,
    ~2 * leg length (0.53 H) * sin(38 deg) = 0.65 H (1.17 m at 1.8 m); below 0.1 H it is a shuffle, not a gait.
    eq. 4.1 at the 3 m/s limit gives 0.98 m (level 0) and 1.16 m (level +0.001) for H = 1.8 m.

gaits:
  jog:
    # The thesis models jogging with a fore-foot (toe) strike and a reduced double-support phase instead of a flight
    # phase (ch. 1.1, ch. 6.2); the hip begins to flex with the left toe strike (sec. 3.2.1 / 4.2.1).
    strike: forefoot
    double_support_fraction: 0.005
    double_support_source: >-
      Kalron et al. (2013), quoted in thesis ch. 1.1: healthy subjects show a double-support phase in jogging of up
      to 0.5 % of the gait cycle. The thesis uses a reduced double support but gives no number; we take Kalron's
      upper bound as the total per stride, split equally between the two foot transfers (0.25 % each, 1.7 ms at
      the 0.697 s stride): the schedule has no flight phase and the swing foot lands as the other lifts off.
    # Lateral distance between the left and right foot centrelines. The thesis gives none.
    step_width_m: 0.06
    step_width_source: >-
      Brindle et al. (2014), Med Sci Sports Exerc 46(11):2144: healthy runners' mean preferred step width ~6 cm (as
      reported in secondary sources; check the original); Arellano & Kram (2011), J Biomech 44:1291: runners prefer a
      narrow step width, between the 0 % and 15 % of leg length they imposed (Cavanagh 1987: feet land close to the
      midline). Feet under the hip joints (+-9 cm, an 18 cm width) made every stance of the first solves need a large
      lateral ZMP swing or ankle eversion torque beyond its strength (docs/formulation.md).
    # Sub-phases of each foot's stance, as fractions of its stance time ("until" = end of the sub-phase), with the
    # contact points (thesis Fig. 5.1: heel, mid-foot, toe centres) that are on the ground.
    stance:
      - {until: 0.15, points: [midfoot, toe]}
      - {until: 0.55, points: [heel, midfoot, toe]}
      - {until: 1.00, points: [midfoot, toe]}
    stance_source: >-
      Fore-foot strike: the ball of the foot lands before the heel comes down ("toe-heel-toe", Lieberman et al.
      2010, Nature 463:531); so the mid-foot (ball) and toe points are loaded at strike, the heel touches in
      mid-stance and lifts for push-off on the fore-foot. The 0.15 / 0.55 boundaries are an assumption (heel down
      soon after strike, heel-off a little after mid-stance); the thesis only says the toe strikes first.
  walk:
    # The thesis's walking baseline (sec. 4.2): heel strike, increased double support, v = 2 m/s, L = 0.5 m.
    strike: heel
    double_support_fraction: 0.24
    double_support_source: >-
      Perry & Burnfield (2010) Gait Analysis: Normal and Pathological Function, 2nd ed.: at normal walking speed each
      double support (loading response 0-12 %, pre-swing 50-62 % of the gait cycle) is ~12 % of the cycle, 24 % in
      all, stance 62 %; Ounpuu (1994) and Novacheck (1998) report the usual ~60/40 stance/swing split of walking.
    step_width_m: null
    step_width_source: >-
      assumption: the feet under the hip joints (null = the model's hip joint separation, 18 cm at 1.8 m); walking
      steps are much wider than running ones (Arellano & Kram 2011 contrast the two), but no walking width was read
      from a source here
    step_length_m: 0.5
    step_length_source: >-
      thesis sec. 4.2: walking stride simulation at 2 m/s with a step length of 0.5 m (eq. 4.1 is for running)
    stance:
      - {until: 0.13, points: [heel]}
      - {until: 0.50, points: [heel, midfoot, toe]}
      - {until: 1.00, points: [midfoot, toe]}
    stance_source: >-
      Perry & Burnfield (2010): initial contact with the heel, the heel rocker carries the foot down to foot flat
      during loading response (0-12 % of the cycle); we put foot flat at 8 % of the cycle = 0.13 of the 62 % stance
      (assumption: within loading response, so the foot is flat before the other foot lifts off). Heel rise at the
      start of terminal stance (31 % = 0.50 of stance), then roll-off over the fore-foot and toes to toe-off (62 %).
