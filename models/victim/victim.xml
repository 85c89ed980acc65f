<mujoco model="victim">
  <!--
    A flood victim floating face up: a person-sized body, 75 kg, density 980 kg/m^3.
    Frame: body origin at the centre of the buoyancy box; x along the body (head at +x),
    y across the shoulders, z up. SI units. Every number and its derivation: README.md.
  -->
  <compiler autolimits="true" angle="radian"/>

  <option integrator="implicitfast"/>

  <default>
    <default class="victim">
      <default class="visual">
        <geom contype="0" conaffinity="0" group="2" density="0" material="skin"/>
      </default>
      <!-- Touches the terrain (conaffinity 1) and vehicle hulls (contype 2), not other victims. -->
      <default class="collision">
        <geom type="box" group="3" contype="1" conaffinity="2" condim="3" friction="0.8 0.005 0.0001"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="skin" rgba="0.85 0.65 0.5 1"/>
    <material name="life_vest" rgba="1.0 0.85 0.0 1"/>
    <material name="clothes" rgba="0.2 0.25 0.5 1"/>
  </asset>

  <worldbody>
    <body name="victim" childclass="victim" pos="0 0 0.05">
      <freejoint name="root"/>
      <!-- Uniform box 1.70 x 0.45 x 0.10 m of 75 kg (volume 0.0765 m^3). -->
      <inertial pos="0 0 0" mass="75" diaginertia="1.328 18.125 19.328"/>
      <geom name="body" class="collision" size="0.85 0.225 0.05"/>
      <geom name="torso_visual" class="visual" type="capsule" size="0.17 0.25" pos="0.25 0 0"
            zaxis="1 0 0" material="life_vest"/>
      <geom name="head_visual" class="visual" type="sphere" size="0.11" pos="0.76 0 0.03"/>
      <geom name="left_leg_visual" class="visual" type="capsule" size="0.07 0.3"
            pos="-0.45 0.1 0" zaxis="1 0 0" material="clothes"/>
      <geom name="right_leg_visual" class="visual" type="capsule" size="0.07 0.3"
            pos="-0.45 -0.1 0" zaxis="1 0 0" material="clothes"/>
      <geom name="left_arm_visual" class="visual" type="capsule" size="0.05 0.25"
            pos="0.3 0.3 0" zaxis="0.3 1 0"/>
      <geom name="right_arm_visual" class="visual" type="capsule" size="0.05 0.25"
            pos="0.3 -0.3 0" zaxis="0.3 -1 0"/>
      <site name="marker" pos="0 0 0" size="0.05" group="4"/>
    </body>
  </worldbody>
</mujoco>
