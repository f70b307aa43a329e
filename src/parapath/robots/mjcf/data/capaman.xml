<mujoco model="capaman">
  <!-- CaPaMan (parapath.robots.mjcf.shipped.capaman_xml, from the shipped capaman.toml): actuated crank0..2, platform body 'platform' -->
  <compiler angle="radian" inertiafromgeom="false" autolimits="true" />
  <option timestep="0.0001" gravity="0 0 -9.80665" jacobian="dense" integrator="Euler">
    <flag contact="disable" />
  </option>
  <default>
    <geom contype="0" conaffinity="0" group="1" />
    <equality solref="0.001 1" solimp="0.999 0.9999 0.001 0.5 2.0" />
  </default>
  <worldbody>
    <body name="crank0" pos="0.1095 -0.1 0" xyaxes="0 1.0 0 0 0 1.0">
      <joint name="crank0" type="hinge" axis="0 0 1" range="0.7853981633974483 2.356194490192345" />
      <inertial pos="0.04 0 0" mass="0.0432" fullinertia="1.8e-06 2.34e-05 2.448e-05 0 0 0" />
      <geom type="capsule" size="0.005" fromto="0 0 0 0.08 0 0" />
      <body name="coupler0" pos="0.18 0 0" xyaxes="0 0 1 1 0 0">
        <joint name="coupler0" type="hinge" axis="1 0 0" pos="0 -0.1 0" />
        <inertial pos="0 0 0" mass="0.1728" fullinertia="0.0003609 4.5e-06 0.0003636 0 0 0" />
        <geom type="capsule" size="0.005" fromto="0 -0.1 0 0 0.1 0" />
        <site name="coupler0_end" pos="0 0.1 0" />
        <body name="bar0">
          <joint name="bar0" type="slide" axis="1 0 0" range="-0.05 0.05" />
          <inertial pos="0 0 0.0298" mass="0.0963" fullinertia="8.3e-05 8.3e-05 8.6e-06 0 0 0" />
          <geom type="capsule" size="0.004" fromto="0 0 0 0 0 0.1" />
          <site name="bar0_top" pos="0 0 0.1" />
          <body name="platform" pos="-0.1095 0 0.1" xyaxes="1.0 0 0 0 1.0 0">
            <joint name="platform" type="ball" pos="0.1095 0 0" />
            <inertial pos="0 0 0" mass="0.4205" fullinertia="0.0006337 0.0006337 0.0012605 0 0 0" />
            <geom type="cylinder" size="0.1 0.005" />
            <site name="platform_ball0" pos="0.1095 0 0" />
            <site name="platform_ball1" pos="-0.05474999999999997 0.09482978171439604 0" />
            <site name="platform_ball2" pos="-0.05475000000000005 -0.094829781714396 0" />
          </body>
        </body>
      </body>
    </body>
    <body name="follower0" pos="0.1095 0.1 0" xyaxes="0 1.0 0 0 0 1.0">
      <joint name="follower0" type="hinge" axis="0 0 1" />
      <inertial pos="0.04 0 0" mass="0.0432" fullinertia="1.8e-06 2.34e-05 2.448e-05 0 0 0" />
      <geom type="capsule" size="0.005" fromto="0 0 0 0.08 0 0" />
      <site name="follower0_tip" pos="0.08 0 0" />
    </body>
    <body name="crank1" pos="0.03185254037844391 0.14482978171439603 0" xyaxes="-0.8660254037844387 -0.4999999999999998 0 0 0 1.0">
      <joint name="crank1" type="hinge" axis="0 0 1" range="0.7853981633974483 2.356194490192345" />
      <inertial pos="0.04 0 0" mass="0.0432" fullinertia="1.8e-06 2.34e-05 2.448e-05 0 0 0" />
      <geom type="capsule" size="0.005" fromto="0 0 0 0.08 0 0" />
      <body name="coupler1" pos="0.18 0 0" xyaxes="0 0 1 1 0 0">
        <joint name="coupler1" type="hinge" axis="1 0 0" pos="0 -0.1 0" />
        <inertial pos="0 0 0" mass="0.1728" fullinertia="0.0003609 4.5e-06 0.0003636 0 0 0" />
        <geom type="capsule" size="0.005" fromto="0 -0.1 0 0 0.1 0" />
        <site name="coupler1_end" pos="0 0.1 0" />
        <body name="bar1">
          <joint name="bar1" type="slide" axis="1 0 0" range="-0.05 0.05" />
          <inertial pos="0 0 0.0298" mass="0.0963" fullinertia="8.3e-05 8.3e-05 8.6e-06 0 0 0" />
          <geom type="capsule" size="0.004" fromto="0 0 0 0 0 0.1" />
          <site name="bar1_top" pos="0 0 0.1" />
        </body>
      </body>
    </body>
    <body name="follower1" pos="-0.14135254037844386 0.04482978171439606 0" xyaxes="-0.8660254037844387 -0.4999999999999998 0 0 0 1.0">
      <joint name="follower1" type="hinge" axis="0 0 1" />
      <inertial pos="0.04 0 0" mass="0.0432" fullinertia="1.8e-06 2.34e-05 2.448e-05 0 0 0" />
      <geom type="capsule" size="0.005" fromto="0 0 0 0.08 0 0" />
      <site name="follower1_tip" pos="0.08 0 0" />
    </body>
    <body name="crank2" pos="-0.14135254037844389 -0.04482978171439596 0" xyaxes="0.8660254037844384 -0.5000000000000004 0 0 0 1.0">
      <joint name="crank2" type="hinge" axis="0 0 1" range="0.7853981633974483 2.356194490192345" />
      <inertial pos="0.04 0 0" mass="0.0432" fullinertia="1.8e-06 2.34e-05 2.448e-05 0 0 0" />
      <geom type="capsule" size="0.005" fromto="0 0 0 0.08 0 0" />
      <body name="coupler2" pos="0.18 0 0" xyaxes="0 0 1 1 0 0">
        <joint name="coupler2" type="hinge" axis="1 0 0" pos="0 -0.1 0" />
        <inertial pos="0 0 0" mass="0.1728" fullinertia="0.0003609 4.5e-06 0.0003636 0 0 0" />
        <geom type="capsule" size="0.005" fromto="0 -0.1 0 0 0.1 0" />
        <site name="coupler2_end" pos="0 0.1 0" />
        <body name="bar2">
          <joint name="bar2" type="slide" axis="1 0 0" range="-0.05 0.05" />
          <inertial pos="0 0 0.0298" mass="0.0963" fullinertia="8.3e-05 8.3e-05 8.6e-06 0 0 0" />
          <geom type="capsule" size="0.004" fromto="0 0 0 0 0 0.1" />
          <site name="bar2_top" pos="0 0 0.1" />
        </body>
      </body>
    </body>
    <body name="follower2" pos="0.03185254037844379 -0.14482978171439603 0" xyaxes="0.8660254037844384 -0.5000000000000004 0 0 0 1.0">
      <joint name="follower2" type="hinge" axis="0 0 1" />
      <inertial pos="0.04 0 0" mass="0.0432" fullinertia="1.8e-06 2.34e-05 2.448e-05 0 0 0" />
      <geom type="capsule" size="0.005" fromto="0 0 0 0.08 0 0" />
      <site name="follower2_tip" pos="0.08 0 0" />
    </body>
  </worldbody>
  <equality>
    <connect name="parallelogram0" site1="follower0_tip" site2="coupler0_end" />
    <connect name="parallelogram1" site1="follower1_tip" site2="coupler1_end" />
    <connect name="parallelogram2" site1="follower2_tip" site2="coupler2_end" />
    <connect name="ball1" site1="bar1_top" site2="platform_ball1" />
    <connect name="ball2" site1="bar2_top" site2="platform_ball2" />
  </equality>
  <actuator>
    <motor name="motor0" joint="crank0" gear="1" />
    <motor name="motor1" joint="crank1" gear="1" />
    <motor name="motor2" joint="crank2" gear="1" />
  </actuator>
  <keyframe>
    <key name="home" qpos="1.0471975511965976 -1.0471975511965976 -0.027239384510367268 0.9856014548620434 -0.04594437300029694 -0.005258671893430254 0.1626383507459115 1.0471975511965976 0.8726646259971648 -0.8726646259971648 0.008726795114655864 0.8726646259971648 1.3962634015954636 -1.3962634015954636 0.00043161915230498227 1.3962634015954636" />
  </keyframe>
  <custom>
    <numeric name="parapath_check_region" data="0.9599310885968813 0.9599310885968813 0.9599310885968813 2.181661564992912 2.181661564992912 2.181661564992912" />
    <numeric name="parapath_check_move" data="1.0471975511965976 0.8726646259971648 1.3962634015954636 1.5707963267948966 2.0943951023931953 1.7453292519943295" />
  </custom>
</mujoco>
