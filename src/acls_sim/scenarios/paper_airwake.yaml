# The paper's scenario in the air behind a carrier: 30 kt of wind over deck (all of it the ship's 30 kt),
# the MIL-F-8785C 3.7.4 components the paper's deck can drive (free air, burble, random wake: the paper's
# heave model has no pitch, so the periodic component is refused).
# The paper scenario (its `base:`) with this air section on top.
# SI units; angles in degrees in this file (radians inside the code).
base: paper
name: paper_airwake
air:
  wind_over_deck: 15.43  # m/s (30 kt) relative to the ship, over the bow
  direction_deg: 0.0
  free_air: true       # 3.7.4.1
  burble: true         # 3.7.4.2, Fig. 12 (from a centre of pitch the carrier preset's lever arm forward)
  periodic: false      # 3.7.4.3 needs the ship's pitch, which the paper's heave model does not have
  random_wake: true    # 3.7.4.4, Fig. 13
  dryden: "off"        # 3.7.3 is the land approach's turbulence: 3.7.4.1's free air is the carrier model's own,
                       # and both on would count it twice (`light` on top makes a stress case)
  seed: 30
