# ss5_carrier in the air behind the carrier: 30 kt of wind over deck (the ship's 15 kn and 15 kn of wind),
# every MIL-F-8785C 3.7.4 component on (free air, burble, periodic locked to the ship's pitch, random wake;
# no Dryden on top, which would count the turbulence twice).
# The ss5_carrier scenario (its `base:`) with this air section on top.
# SI units; angles in degrees in this file (radians inside the code).
base: ss5_carrier
name: ss5_carrier_airwake
air:
  wind_over_deck: 15.43  # m/s (30 kt) relative to the ship, over the bow
  direction_deg: 0.0
  free_air: true       # 3.7.4.1
  burble: true         # 3.7.4.2, Fig. 12
  periodic: true       # 3.7.4.3, driven by the sea's pitch of this ship
  random_wake: true    # 3.7.4.4, Fig. 13
  dryden: "off"        # 3.7.3 is the land approach's turbulence: 3.7.4.1's free air is the carrier model's own,
                       # and both on would count it twice (`light` on top makes a stress case)
  seed: 30             # each component draws from its own child of this seed
