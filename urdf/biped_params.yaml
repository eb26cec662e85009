# Physical parameters of the shipped biped (read by biped.urdf.xacro and by biped_pin.model).
#
# Source of the anthropometry: D. A. Winter, "Biomechanics and Motor Control of Human
# Movement", 4th ed., Wiley 2009, Table 4.1 (segment mass / body mass, centre of mass /
# segment length from the proximal end, radius of gyration about the centre of mass /
# segment length) and Fig. 4.1 (segment lengths / body height). Subject: 75 kg, 1.75 m.
#
#   segment  length/H   mass/M   COM/L (prox.)  gyration/L (COM)
#   thigh    0.245      0.100    0.433          0.323   (greater trochanter -> femoral condyles)
#   shank    0.246      0.0465   0.433          0.302   (femoral condyles -> medial malleolus)
#   foot     0.152      0.0145   0.500          0.475   (lateral malleolus -> head metatarsal II)
#   hip joint width 0.191 H, so each hip joint sits 0.0955 H from the mid-hip base.
#
# The paper's model puts each centre of mass on the line through the link's joints and lets
# the foot hang along the shank at theta = 0; the URDF follows it so that the closed form
# (biped_pin.paper) applies exactly. Inertia is the principal moment about the joint axis
# (m (k L)^2); the two other principal moments are those of a slender rod (about the axis) and
# the same value, which satisfies the triangle inequality.
subject:
  mass: 75.0          # [kg]
  height: 1.75        # [m]
  hip_width_fraction: 0.191
segments:
  thigh: {length_fraction: 0.245, mass_fraction: 0.100, com_fraction: 0.433, gyration_fraction: 0.323, radius: 0.035}
  shank: {length_fraction: 0.246, mass_fraction: 0.0465, com_fraction: 0.433, gyration_fraction: 0.302, radius: 0.030}
  foot: {length_fraction: 0.152, mass_fraction: 0.0145, com_fraction: 0.500, gyration_fraction: 0.475, radius: 0.025}
# Joint limits in model coordinates [rad] (q = offset + sign * anatomical angle, see
# docs/conventions.md): hip flexion -30..+120 deg, knee flexion 0..130 deg (q = -flexion),
# ankle dorsiflexion -50..+30 deg around the foot-forward neutral q = pi/2.
# Effort limits [N m] and velocity limits [rad/s] of a typical lower-limb exoskeleton actuator.
joints:
  hip: {lower: -0.5236, upper: 2.0944, effort: 120.0, velocity: 10.0}
  knee: {lower: -2.2689, upper: 0.0, effort: 100.0, velocity: 10.0}
  ankle: {lower: 0.6981, upper: 2.0944, effort: 60.0, velocity: 10.0}
# Joint armature (reflected rotor inertia) [kg m^2], applied to model.armature (URDF has no
# field for it). 0.05 kg m^2 = a 5e-6 kg m^2 motor rotor behind a 100:1 harmonic drive, typical
# of exoskeleton joints. It also sets the fastest closed-loop pole: with the default derivative
# gain Kv and the lightest joint (the ankle, about 0.037 kg m^2 of foot inertia about the joint),
# the pole is near -Kv / (I_ankle + armature); without armature RK4 at dt = 1 ms would be
# unstable for Kv in the hundreds.
armature: 0.05
gravity: 9.81          # [m/s^2], along -z of the base frame
