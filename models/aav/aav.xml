<mujoco model="aav">
  <!--
    Four-wheeled amphibious rescue vehicle (AAV). SI units (m, kg, s, N, rad).
    Frame: chassis origin at the centre of the hull box; x forward, y left, z up.
    Every number and its derivation: README.md in this folder.
  -->
  <compiler autolimits="true" angle="radian"/>

  <option integrator="implicitfast"/>

  <default>
    <default class="aav">
      <joint damping="1.0" armature="0.01"/>
      <default class="visual">
        <geom type="box" contype="0" conaffinity="0" group="2" density="0"/>
      </default>
      <!-- Wheels (contype 1) touch only the terrain (conaffinity 1); the hull (contype 3,
           conaffinity 2) also touches other hulls and the victims (in the arena another
           vehicle is met by the fender, and the hulls' contact between vehicles is excluded). -->
      <default class="collision">
        <geom group="3" contype="1" conaffinity="0" condim="3" friction="1.0 0.005 0.0001"/>
        <default class="hull">
          <geom type="box" contype="3" conaffinity="2" friction="0.6 0.005 0.0001"/>
        </default>
        <default class="fender">
          <!-- The fender collar (README.md, "Fenders"): the hull's plan outline rounded, a
               capsule 3.6 m long and 1.8 m wide; fenders touch only other vehicles' fenders
               (contype/conaffinity 4), within a margin of the two collars (2 × 0.5 m), as the
               linear spring of a stated pneumatic-fender rating (solref for m = 1500 kg). -->
          <geom type="capsule" contype="4" conaffinity="4" friction="0.5 0.005 0.0001" margin="1.0"
                solref="1.0607 0.1" solimp="0.99 0.99 0.001"/>
        </default>
        <default class="wheel_collision">
          <!-- Wheel compliance: the model has no suspension, so the wheel contact stands for
               tyre and suspension in series, at the vehicle's ride frequency 1.0 Hz: solref
               time constant 1/ω = 1/(2π · 1.0 Hz) ≈ 0.16 s (≈ 15 kN/m against a quarter of
               the vehicle, 375 kg), critically damped. README.md, "Contact". -->
          <geom type="sphere" size="0.4" solref="0.16 1"/>
        </default>
      </default>
      <default class="wheel_visual">
        <geom type="cylinder" size="0.4 0.125" zaxis="0 1 0" contype="0" conaffinity="0" group="2"
              density="0" material="tyre"/>
      </default>
      <default class="steer">
        <joint axis="0 0 1" range="-0.6 0.6" damping="120" armature="0.1"/>
        <position kp="2000" ctrlrange="-0.6 0.6" forcerange="-3000 3000"/>
      </default>
      <default class="spin">
        <!-- The brake is dry friction on this joint (dof_frictionloss, set by the controller);
             a stiff friction impedance keeps the held wheel from creeping. -->
        <joint axis="0 1 0" damping="1.0" armature="0.01" solimpfriction="0.99 0.999 0.001"/>
      </default>
      <default class="drive">
        <motor gear="1" ctrlrange="-800 800"/>
      </default>
      <default class="jet">
        <motor gear="1 0 0 0 0 0" ctrlrange="-600 1500"/>
      </default>
    </default>
  </default>

  <asset>
    <material name="hull_paint" rgba="0.92 0.45 0.08 1"/>
    <material name="deck" rgba="0.25 0.25 0.27 1"/>
    <material name="glass" rgba="0.15 0.25 0.35 0.8"/>
    <material name="tyre" rgba="0.08 0.08 0.08 1"/>
    <material name="hub" rgba="0.7 0.7 0.72 1"/>
    <material name="jet" rgba="0.35 0.35 0.4 1"/>
    <material name="beacon" rgba="0.1 0.5 1.0 1"/>
  </asset>

  <worldbody>
    <body name="chassis" childclass="aav" pos="0 0 0.8">
      <freejoint name="root"/>
      <!-- 1310 kg sprung mass; uniform-box inertia of the 3.6 x 1.8 x 1.0 m hull about the
           centre of mass, 0.2 m below the hull centre (engine and batteries low) and 0.034 m aft so
           that the whole vehicle balances over the hull centre (floats level). -->
      <inertial pos="-0.034 0 -0.2" mass="1310" diaginertia="462.9 1523.9 1768.5"/>
      <geom name="hull" class="hull" size="1.8 0.9 0.5"/>
      <geom name="fender" class="fender" size="0.9 0.9" zaxis="1 0 0"/>
      <geom name="hull_visual" class="visual" size="1.8 0.9 0.5" material="hull_paint"/>
      <geom name="deck_visual" class="visual" size="1.2 0.8 0.02" pos="-0.4 0 0.52" material="deck"/>
      <geom name="windshield_visual" class="visual" size="0.03 0.75 0.2" pos="0.8 0 0.7"
            euler="0 -0.5 0" material="glass"/>
      <geom name="bow_visual" class="visual" size="0.25 0.9 0.35" pos="1.7 0 0.05"
            euler="0 0.6 0" material="hull_paint"/>
      <geom name="mast_visual" class="visual" type="cylinder" size="0.03 0.15" pos="0.3 0 0.65"
            material="hub"/>
      <geom name="beacon_visual" class="visual" type="sphere" size="0.07" pos="0.3 0 0.82"
            material="beacon"/>
      <site name="sensor" pos="0.3 0 0.82" size="0.05" group="4"/>
      <camera name="chase" mode="targetbody" target="chassis" pos="-10 0 4.5" fovy="50"/>
      <camera name="driver" mode="fixed" pos="0.4 0 0.9" xyaxes="0 -1 0 0.2 0 1" fovy="70"/>

      <body name="front_left_knuckle" pos="1.5 0.9 -0.4">
        <inertial pos="0 0 0" mass="15" diaginertia="0.23 0.23 0.23"/>
        <joint name="front_left_steer" class="steer"/>
        <site name="front_left_jet" pos="0 0 0" size="0.05" group="4"/>
        <geom name="front_left_jet_visual" class="visual" type="cylinder" size="0.09 0.2"
              pos="-0.25 -0.25 0" zaxis="1 0 0" material="jet"/>
        <body name="front_left_wheel">
          <inertial pos="0 0 0" mass="40" diaginertia="1.81 3.2 1.81"/>
          <joint name="front_left_spin" class="spin"/>
          <geom name="front_left_wheel" class="wheel_collision"/>
          <geom name="front_left_tyre_visual" class="wheel_visual"/>
          <geom name="front_left_hub_visual" class="visual" type="cylinder" size="0.2 0.13"
                zaxis="0 1 0" material="hub"/>
        </body>
      </body>
      <body name="front_right_knuckle" pos="1.5 -0.9 -0.4">
        <inertial pos="0 0 0" mass="15" diaginertia="0.23 0.23 0.23"/>
        <joint name="front_right_steer" class="steer"/>
        <site name="front_right_jet" pos="0 0 0" size="0.05" group="4"/>
        <geom name="front_right_jet_visual" class="visual" type="cylinder" size="0.09 0.2"
              pos="-0.25 0.25 0" zaxis="1 0 0" material="jet"/>
        <body name="front_right_wheel">
          <inertial pos="0 0 0" mass="40" diaginertia="1.81 3.2 1.81"/>
          <joint name="front_right_spin" class="spin"/>
          <geom name="front_right_wheel" class="wheel_collision"/>
          <geom name="front_right_tyre_visual" class="wheel_visual"/>
          <geom name="front_right_hub_visual" class="visual" type="cylinder" size="0.2 0.13"
                zaxis="0 1 0" material="hub"/>
        </body>
      </body>
      <body name="rear_left_wheel" pos="-1.5 0.9 -0.4">
        <inertial pos="0 0 0" mass="40" diaginertia="1.81 3.2 1.81"/>
        <joint name="rear_left_spin" class="spin"/>
        <geom name="rear_left_wheel" class="wheel_collision"/>
        <geom name="rear_left_tyre_visual" class="wheel_visual"/>
        <geom name="rear_left_hub_visual" class="visual" type="cylinder" size="0.2 0.13"
              zaxis="0 1 0" material="hub"/>
      </body>
      <body name="rear_right_wheel" pos="-1.5 -0.9 -0.4">
        <inertial pos="0 0 0" mass="40" diaginertia="1.81 3.2 1.81"/>
        <joint name="rear_right_spin" class="spin"/>
        <geom name="rear_right_wheel" class="wheel_collision"/>
        <geom name="rear_right_tyre_visual" class="wheel_visual"/>
        <geom name="rear_right_hub_visual" class="visual" type="cylinder" size="0.2 0.13"
              zaxis="0 1 0" material="hub"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="front_left_steer" class="steer" joint="front_left_steer"/>
    <position name="front_right_steer" class="steer" joint="front_right_steer"/>
    <motor name="front_left_drive" class="drive" joint="front_left_spin"/>
    <motor name="front_right_drive" class="drive" joint="front_right_spin"/>
    <motor name="front_left_jet" class="jet" site="front_left_jet"/>
    <motor name="front_right_jet" class="jet" site="front_right_jet"/>
  </actuator>
</mujoco>
