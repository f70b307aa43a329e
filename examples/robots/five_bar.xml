<!--
  Planar five-bar linkage (2 DOF, RR-RR), a parapath example with no hand-written model.

  Topology: two proximal links (cranks) turn about base hinges q1 and q2, the actuated joints;
  two distal links hang on passive elbow hinges p1 and p2. MuJoCo's tree stops at the distal
  links: the loop is closed by one `connect` equality that makes the site "tip" of the left
  distal link coincide with the site "tip_r" of the right one (a revolute joint at the tip,
  since every hinge axis is the same). The tip site "tip" is the point parapath plans for.

  Plane and gravity: the linkage moves in the vertical x-z plane (hinge axes along y) and
  gravity (-z) lies in that plane, so the cranks carry the weight of the links.
  The y row of the connect constraint is identically zero (the plane is kept by the joints):
  the closure Jacobian has rank 2 of 3.

  Home pose (qpos0, the configuration written below, assembled exactly; every length in m):
    base hinges A1 = (-0.05, 0, 0), A2 = (0.05, 0, 0)     (base length 0.10)
    cranks 0.20 long at 120 deg (left) and 60 deg (right) from +x
    elbows B1 = (-0.15, 0, 0.173205), B2 = (0.15, 0, 0.173205)
    distal links 0.25 long, tip P = (0, 0, 0.373205)       (|P - B1| = hypot(0.15, 0.2))
  Joint coordinates: q1, q2 are absolute crank angles from +x towards +z (hinge axis -y, ref =
  the home angle, so qpos is the angle itself); p1, p2 are elbow angles relative to the crank
  (0 at home).

  Sizes and masses: a table-top lab five-bar (links 0.2 / 0.25 m, like the small planar
  five-bars of robotics labs); links are solid aluminium capsules, radius 8 mm, density
  2700 kg/m^3 (aluminium 6061), so MuJoCo computes the masses from the geometry:
  crank 0.20 m -> 0.109 kg, distal 0.25 m -> 0.134 kg (plus the hemispherical caps).
  A 0.1 kg end effector (pen holder) sits on the tip. Motors are on the base and not modelled.
  No damping, armature, friction or contacts: parapath's inverse dynamics is rigid-body only.
-->
<mujoco model="five_bar">
  <compiler angle="degree" autolimits="true"/>
  <option gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <default>
    <geom type="capsule" size="0.008" density="2700" contype="0" conaffinity="0"/>
    <joint type="hinge" axis="0 -1 0" damping="0" armature="0"/>
  </default>

  <worldbody>
    <geom name="base" type="box" size="0.08 0.02 0.01" pos="0 0 -0.012" density="0"/>
    <!-- left leg: crank q1 at A1, elbow p1 at B1 -->
    <body name="crank_l" pos="-0.05 0 0">
      <!-- crank angle from +x; range keeps the left elbow outboard of the base -->
      <joint name="q1" ref="120" range="70 200"/>
      <geom name="crank_l" fromto="0 0 0  -0.1 0 0.173205081"/>
      <body name="distal_l" pos="-0.1 0 0.173205081">
        <!-- elbow angle relative to the crank, 0 at home; the leg is straight (a serial
             singularity) at p1 = +66.87 deg and folded at -113.13 deg: the range keeps the
             elbow in its home working mode, away from both -->
        <joint name="p1" range="-100 55"/>
        <geom name="distal_l" fromto="0 0 0  0.15 0 0.2"/>
        <geom name="effector" type="sphere" size="0.015" pos="0.15 0 0.2" mass="0.1"/>
        <site name="tip" pos="0.15 0 0.2" size="0.005"/>
      </body>
    </body>
    <!-- right leg: crank q2 at A2, elbow p2 at B2 -->
    <body name="crank_r" pos="0.05 0 0">
      <joint name="q2" ref="60" range="-20 110"/>
      <geom name="crank_r" fromto="0 0 0  0.1 0 0.173205081"/>
      <body name="distal_r" pos="0.1 0 0.173205081">
        <!-- mirror image of p1: straight at -66.87 deg, folded at +113.13 deg -->
        <joint name="p2" range="-55 100"/>
        <geom name="distal_r" fromto="0 0 0  -0.15 0 0.2"/>
        <site name="tip_r" pos="-0.15 0 0.2" size="0.005"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- the loop closure: the two distal links meet at the tip (a revolute joint, axis y) -->
    <connect name="tip_joint" site1="tip" site2="tip_r"/>
  </equality>
</mujoco>
