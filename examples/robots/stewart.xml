<!--
  6-UPS Gough-Stewart platform (6 DOF), a parapath example with no hand-written model.

  Topology: six legs, each a universal joint at the base (two hinges u<i>a, u<i>b), a
  prismatic actuator (slide joint leg<i>, the actuated coordinate: the leg length in m) and a
  ball joint at the platform. MuJoCo's tree carries the platform on leg 1 (its ball joint as
  three hinges s1x, s1y, s1z); the ball joints of legs 2-6 are the five `connect` equalities
  at the end: site rod<i>_tip of the rod coincides with site plat_b<i> of the platform.
  Mobility: 21 joint coordinates - 15 closure rows = 6; the 15 passive coordinates (10 + 2
  universal-joint hinges, 3 ball hinges) follow from the six leg lengths. No leg can spin about
  its axis (the universal joint stops it), so there is no idle freedom.
  The site "platform" is the platform centre (parapath's platform pose).

  Geometry (m), the usual 6-6 arrangement of joint pairs (all z = 0 at the base plate top):
    base joints a_i on a circle of radius 0.25 at -10, 10, 110, 130, 230, 250 deg
    platform joints b_i (platform frame) on radius 0.15 at -50, 50, 70, 170, 190, 290 deg
    leg i joins a_i to b_i; home pose: platform centre (0, 0, 0.40), no rotation,
    all home leg lengths |p + R b_i - a_i| = 0.4330666 m (the qpos0 written below).
  Universal-joint hinges: range +-40 deg (a cardan joint's usual capacity).
  Leg coordinates: the slide `ref` is the home length, so qpos is the leg length itself;
  range 0.36-0.51 m (stroke 150 mm, as a compact electric cylinder).

  Sizes and masses: a half-metre laboratory hexapod (base 0.5 m across, platform 0.36 m);
  the masses follow from the geometry and material densities (MuJoCo computes them):
    platform: aluminium disc (2700 kg/m^3), radius 0.18 m, 20 mm thick -> 5.50 kg
    cylinder housings: aluminium, radius 25 mm, 0.20 m long -> 1.06 kg each
    piston rods: steel (7850 kg/m^3) capsules, radius 10 mm, 0.25 m long -> 0.65 kg each
  Gravity -z. No damping, armature, friction or contacts: rigid-body dynamics only.
-->
<mujoco model="stewart_6ups">
  <compiler angle="degree" autolimits="true"/>
  <option gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>
  <default>
    <geom contype="0" conaffinity="0"/>
    <joint damping="0" armature="0"/>
  </default>

  <worldbody>
    <geom name="base" type="cylinder" size="0.3 0.01" pos="0 0 -0.01" density="0"/>
    <!-- leg 1: base joint a_1 at -10 deg, platform joint b_1 at -50 deg -->
    <body name="housing1" pos="0.246201938253052 -0.0434120444167326 0">
      <joint name="u1a" type="hinge" axis="0.430763450382947 -0.902464874559769 0" range="-40 40"/>
      <joint name="u1b" type="hinge" axis="0.833557615836273 0.397872720382355 0.383247960799393" range="-40 40"/>
      <geom name="housing1" type="cylinder" fromto="0 0 0  -0.0691735645736222 -0.0330178427892349 0.184729099011835" size="0.025"
            density="2700"/>
      <body name="rod1">
        <joint name="leg1" type="slide" axis="-0.345867822868111 -0.165089213946175 0.923645495059174" ref="0.433066584679627" range="0.36 0.51"/>
        <geom name="rod1" type="capsule" fromto="-0.0633168410830433 -0.0302223185645705 0.169088626235206  -0.149783796800071 -0.0714946220511141 0.4" size="0.01"
              density="7850"/>
        <site name="rod1_tip" pos="-0.149783796800071 -0.0714946220511141 0.4" size="0.008"/>
        <!-- the platform hangs on leg 1 by a ball joint written as three hinges (x, y, z):
             no quaternion coordinates, and no gimbal lock within the joint ranges (the
             middle hinge would lock at 90 deg; the platform tilts less than 30 deg) -->
        <body name="platform" pos="-0.149783796800071 -0.0714946220511141 0.4">
          <joint name="s1x" type="hinge" axis="1 0 0" range="-60 60"/>
          <joint name="s1y" type="hinge" axis="0 1 0" range="-60 60"/>
          <joint name="s1z" type="hinge" axis="0 0 1" range="-60 60"/>
          <geom name="platform" type="cylinder" pos="-0.0964181414529809 0.114906666467847 0" size="0.18 0.01" density="2700"/>
          <site name="platform" pos="-0.0964181414529809 0.114906666467847 0" size="0.01"/>
          <site name="plat_b2" pos="0 0.229813332935693 0" size="0.008"/>
          <site name="plat_b3" pos="-0.0451151199541306 0.255860559585733 0" size="0.008"/>
          <site name="plat_b4" pos="-0.244139304404812 0.140953893117886 0" size="0.008"/>
          <site name="plat_b5" pos="-0.244139304404812 0.0888594398178071 0" size="0.008"/>
          <site name="plat_b6" pos="-0.0451151199541306 -0.0260472266500396 0" size="0.008"/>
        </body>
      </body>
    </body>
    <!-- leg 2: base joint a_2 at 10 deg, platform joint b_2 at 50 deg -->
    <body name="housing2" pos="0.246201938253052 0.0434120444167326 0">
      <joint name="u2a" type="hinge" axis="-0.430763450382947 -0.902464874559769 0" range="-40 40"/>
      <joint name="u2b" type="hinge" axis="0.833557615836273 -0.397872720382355 0.383247960799393" range="-40 40"/>
      <geom name="housing2" type="cylinder" fromto="0 0 0  -0.0691735645736222 0.0330178427892349 0.184729099011835" size="0.025"
            density="2700"/>
      <body name="rod2">
        <joint name="leg2" type="slide" axis="-0.345867822868111 0.165089213946175 0.923645495059174" ref="0.433066584679627" range="0.36 0.51"/>
        <geom name="rod2" type="capsule" fromto="-0.0633168410830433 0.0302223185645705 0.169088626235206  -0.149783796800071 0.0714946220511141 0.4" size="0.01"
              density="7850"/>
        <site name="rod2_tip" pos="-0.149783796800071 0.0714946220511141 0.4" size="0.008"/>
      </body>
    </body>
    <!-- leg 3: base joint a_3 at 110 deg, platform joint b_3 at 70 deg -->
    <body name="housing3" pos="-0.0855050358314172 0.234923155196477 0">
      <joint name="u3a" type="hinge" axis="0.566175782200423 0.824284528333353 0" range="-40 40"/>
      <joint name="u3b" type="hinge" axis="-0.761346691242078 0.522945710641025 0.383247960799393" range="-40 40"/>
      <geom name="housing3" type="cylinder" fromto="0 0 0  0.0631810729204494 -0.0433971427964627 0.184729099011835" size="0.025"
            density="2700"/>
      <body name="rod3">
        <joint name="leg3" type="slide" axis="0.315905364602247 -0.216985713982313 0.923645495059174" ref="0.433066584679627" range="0.36 0.51"/>
        <geom name="rod3" type="capsule" fromto="0.0578317161797057 -0.0397228335830125 0.169088626235206  0.136808057330267 -0.0939692620785909 0.4" size="0.01"
              density="7850"/>
        <site name="rod3_tip" pos="0.136808057330267 -0.0939692620785909 0.4" size="0.008"/>
      </body>
    </body>
    <!-- leg 4: base joint a_4 at 130 deg, platform joint b_4 at 170 deg -->
    <body name="housing4" pos="-0.160696902421635 0.191511110779745 0">
      <joint name="u4a" type="hinge" axis="0.996939232583369 0.0781803462264153 0" range="-40 40"/>
      <joint name="u4b" type="hinge" axis="-0.072210924594195 0.92081843102338 0.383247960799393" range="-40 40"/>
      <geom name="housing4" type="cylinder" fromto="0 0 0  0.00599249165317283 -0.0764149855856976 0.184729099011835" size="0.025"
            density="2700"/>
      <body name="rod4">
        <joint name="leg4" type="slide" axis="0.0299624582658642 -0.382074927928488 0.923645495059174" ref="0.433066584679627" range="0.36 0.51"/>
        <geom name="rod4" type="capsule" fromto="0.00548512490333761 -0.069945152147583 0.169088626235206  0.0129757394698037 -0.165463884129705 0.4" size="0.01"
              density="7850"/>
        <site name="rod4_tip" pos="0.0129757394698037 -0.165463884129705 0.4" size="0.008"/>
      </body>
    </body>
    <!-- leg 5: base joint a_5 at 230 deg, platform joint b_5 at 190 deg -->
    <body name="housing5" pos="-0.160696902421635 -0.191511110779744 0">
      <joint name="u5a" type="hinge" axis="-0.996939232583369 0.0781803462264155 0" range="-40 40"/>
      <joint name="u5b" type="hinge" axis="-0.0722109245941952 -0.92081843102338 0.383247960799393" range="-40 40"/>
      <geom name="housing5" type="cylinder" fromto="0 0 0  0.00599249165317284 0.0764149855856976 0.184729099011835" size="0.025"
            density="2700"/>
      <body name="rod5">
        <joint name="leg5" type="slide" axis="0.0299624582658642 0.382074927928488 0.923645495059174" ref="0.433066584679627" range="0.36 0.51"/>
        <geom name="rod5" type="capsule" fromto="0.00548512490333763 0.0699451521475829 0.169088626235206  0.0129757394698037 0.165463884129705 0.4" size="0.01"
              density="7850"/>
        <site name="rod5_tip" pos="0.0129757394698037 0.165463884129705 0.4" size="0.008"/>
      </body>
    </body>
    <!-- leg 6: base joint a_6 at 250 deg, platform joint b_6 at 290 deg -->
    <body name="housing6" pos="-0.0855050358314171 -0.234923155196477 0">
      <joint name="u6a" type="hinge" axis="-0.566175782200423 0.824284528333353 0" range="-40 40"/>
      <joint name="u6b" type="hinge" axis="-0.761346691242078 -0.522945710641025 0.383247960799393" range="-40 40"/>
      <geom name="housing6" type="cylinder" fromto="0 0 0  0.0631810729204494 0.0433971427964627 0.184729099011835" size="0.025"
            density="2700"/>
      <body name="rod6">
        <joint name="leg6" type="slide" axis="0.315905364602247 0.216985713982313 0.923645495059174" ref="0.433066584679627" range="0.36 0.51"/>
        <geom name="rod6" type="capsule" fromto="0.0578317161797057 0.0397228335830125 0.169088626235206  0.136808057330267 0.0939692620785909 0.4" size="0.01"
              density="7850"/>
        <site name="rod6_tip" pos="0.136808057330267 0.0939692620785909 0.4" size="0.008"/>
      </body>
    </body>
  </worldbody>

  <equality>
    <!-- ball joints of legs 2-6 at the platform: the five loop closures -->
    <connect name="ball2" site1="rod2_tip" site2="plat_b2"/>
    <connect name="ball3" site1="rod3_tip" site2="plat_b3"/>
    <connect name="ball4" site1="rod4_tip" site2="plat_b4"/>
    <connect name="ball5" site1="rod5_tip" site2="plat_b5"/>
    <connect name="ball6" site1="rod6_tip" site2="plat_b6"/>
  </equality>
</mujoco>
