<mujoco model="delta">
  <!-- Delta robot (parapath.robots.mjcf.shipped.delta_xml, from the shipped delta.toml): actuated arm0..2, platform body 'platform' -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true" />
  <option gravity="0 0 -9.80665" jacobian="dense" integrator="Euler">
    <flag contact="disable" />
  </option>
  <default>
    <geom contype="0" conaffinity="0" group="1" />
  </default>
  <worldbody>
    <body name="arm0" pos="0.16367879999999999 0 0" xyaxes="1.0 0 0 0 1.0 0">
      <joint name="arm0" type="hinge" axis="0 1 0" range="-0.6981317007977318 1.3962634015954636" />
      <inertial pos="0.2018 0 0" mass="0.9505" fullinertia="0.0010525 0.050526 0.051213 0 0 0" />
      <geom type="capsule" size="0.02" fromto="0 0 0 0.524 0 0" />
      <body name="rod0a" pos="0.524 -0.0655 0">
        <joint name="rod0a" type="ball" />
        <inertial pos="0 0 0.622" mass="0.176" fullinertia="0.033018 0.033018 8.25e-06 0 0 0" />
        <geom type="capsule" size="0.008" fromto="0 0 0 0 0 1.244" />
        <site name="rod0a_tip" pos="0 0 1.244" />
      </body>
      <body name="rod0b" pos="0.524 0.0655 0">
        <joint name="rod0b" type="ball" />
        <inertial pos="0 0 0.622" mass="0.176" fullinertia="0.033018 0.033018 8.25e-06 0 0 0" />
        <geom type="capsule" size="0.008" fromto="0 0 0 0 0 1.244" />
        <site name="rod0b_tip" pos="0 0 1.244" />
      </body>
    </body>
    <body name="arm1" pos="-0.08183939999999995 0.14174999886095238 0" xyaxes="-0.4999999999999998 0.8660254037844387 0 -0.8660254037844387 -0.4999999999999998 0">
      <joint name="arm1" type="hinge" axis="0 1 0" range="-0.6981317007977318 1.3962634015954636" />
      <inertial pos="0.2018 0 0" mass="0.9505" fullinertia="0.0010525 0.050526 0.051213 0 0 0" />
      <geom type="capsule" size="0.02" fromto="0 0 0 0.524 0 0" />
      <body name="rod1a" pos="0.524 -0.0655 0">
        <joint name="rod1a" type="ball" />
        <inertial pos="0 0 0.622" mass="0.176" fullinertia="0.033018 0.033018 8.25e-06 0 0 0" />
        <geom type="capsule" size="0.008" fromto="0 0 0 0 0 1.244" />
        <site name="rod1a_tip" pos="0 0 1.244" />
      </body>
      <body name="rod1b" pos="0.524 0.0655 0">
        <joint name="rod1b" type="ball" />
        <inertial pos="0 0 0.622" mass="0.176" fullinertia="0.033018 0.033018 8.25e-06 0 0 0" />
        <geom type="capsule" size="0.008" fromto="0 0 0 0 0 1.244" />
        <site name="rod1b_tip" pos="0 0 1.244" />
      </body>
    </body>
    <body name="arm2" pos="-0.08183940000000006 -0.14174999886095233 0" xyaxes="-0.5000000000000004 -0.8660254037844384 0 0.8660254037844384 -0.5000000000000004 0">
      <joint name="arm2" type="hinge" axis="0 1 0" range="-0.6981317007977318 1.3962634015954636" />
      <inertial pos="0.2018 0 0" mass="0.9505" fullinertia="0.0010525 0.050526 0.051213 0 0 0" />
      <geom type="capsule" size="0.02" fromto="0 0 0 0.524 0 0" />
      <body name="rod2a" pos="0.524 -0.0655 0">
        <joint name="rod2a" type="ball" />
        <inertial pos="0 0 0.622" mass="0.176" fullinertia="0.033018 0.033018 8.25e-06 0 0 0" />
        <geom type="capsule" size="0.008" fromto="0 0 0 0 0 1.244" />
        <site name="rod2a_tip" pos="0 0 1.244" />
      </body>
      <body name="rod2b" pos="0.524 0.0655 0">
        <joint name="rod2b" type="ball" />
        <inertial pos="0 0 0.622" mass="0.176" fullinertia="0.033018 0.033018 8.25e-06 0 0 0" />
        <geom type="capsule" size="0.008" fromto="0 0 0 0 0 1.244" />
        <site name="rod2b_tip" pos="0 0 1.244" />
      </body>
    </body>
    <body name="platform">
      <freejoint name="platform" />
      <inertial pos="0 0 0" mass="0.7469" fullinertia="0.001737 0.001737 0.0034603 0 0 0" />
      <geom type="cylinder" size="0.09 0.004" />
      <site name="wrist0a" pos="0.0438786 -0.0655 0" />
      <site name="wrist0b" pos="0.0438786 0.0655 0" />
      <site name="wrist1a" pos="0.03478536394788075 0.07074998228249585 0" />
      <site name="wrist1b" pos="-0.07866396394788072 0.005249982282495881 0" />
      <site name="wrist2a" pos="-0.07866396394788074 -0.005249982282495826 0" />
      <site name="wrist2b" pos="0.03478536394788069 -0.07074998228249588 0" />
    </body>
  </worldbody>
  <equality>
    <connect name="rod0a" site1="rod0a_tip" site2="wrist0a" />
    <connect name="rod0b" site1="rod0b_tip" site2="wrist0b" />
    <connect name="rod1a" site1="rod1a_tip" site2="wrist1a" />
    <connect name="rod1b" site1="rod1b_tip" site2="wrist1b" />
    <connect name="rod2a" site1="rod2a_tip" site2="wrist2a" />
    <connect name="rod2b" site1="rod2b_tip" site2="wrist2b" />
  </equality>
  <actuator>
    <motor name="motor0" joint="arm0" gear="1" />
    <motor name="motor1" joint="arm1" gear="1" />
    <motor name="motor2" joint="arm2" gear="1" />
  </actuator>
  <keyframe>
    <key name="home" qpos="0.07639534329597097 -0.25926973459738334 0.6765722302798169 0.6578595630693548 -0.2055480897848345 -0.25926973459738334 0.6765722302798169 0.6578595630693548 -0.2055480897848345 -0.42937601322515784 -0.29665060885723965 0.668095387870394 0.6418710277498345 -0.23162157219548404 -0.29665060885723965 0.668095387870394 0.6418710277498345 -0.23162157219548404 -0.20234512728833076 -0.19300700134932333 0.6345862447306099 0.6802560528434439 -0.31192995687926894 -0.19300700134932333 0.6345862447306099 0.6802560528434439 -0.31192995687926894 -0.19999999999999993 0.10000000000000005 -0.9500000000000002 1.0 0 0 0" />
  </keyframe>
  <custom>
    <numeric name="parapath_check_region" data="0 0 0 0.6981317007977318 0.6981317007977318 0.6981317007977318" />
    <numeric name="parapath_check_move" data="0.07639534329597097 -0.42937601322515784 -0.20234512728833076 -0.03412305307726493 0.1796456725240536 0.08475800434716474" />
  </custom>
</mujoco>
