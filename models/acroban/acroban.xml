<!--
  Acroban (Ly, Lapeyre & Oudeyer 2011; the humanoid of the developmental walking paper, section III),
  as a MuJoCo model for devlearn. The paper's V-REP model was never published: this one is rebuilt
  from the figures the paper gives and from the open Poppy Humanoid (Acroban's successor, which
  inherited its 5-joint trunk). Sources and choices, by topic (models/acroban/README.md has more):

  * Size and mass: "small (about 70cm) and lightweight (about 5kg)" (paper III-A). Head top at
    0.70 m, total robot mass 5.0 kg (the trolley is a separate kinematic tree and is not counted).
  * Proportions: Poppy Humanoid URDF (0.81 m): thigh 0.182 m, shin 0.180 m, hips 0.133 m apart,
    pelvis 0.42 m above the sole. Scaled by 0.70/0.81 = 0.86: thigh and shin 0.16 m, hips 0.09 m
    apart, pelvis 0.395 m above the sole. Foot 0.12 x 0.07 m (Poppy's foot, slightly shortened).
  * Mass split: Poppy's masses (pelvis .185, thigh .116, shin .116, foot .047, chest .263,
    head .189 kg of 2.6 kg) scaled to 5 kg (x1.9), with the heavier RX-64-class servos of the hips and
    trunk lumped in the bodies that carry them. The trunk (pelvis to head, arms excluded) carries
    about half of the mass, as the paper stresses (III-A3: "the trunk represents 60% of the total
    weight for humans").
  * Joints, revolute only (III-A): vertebral column with 5 joints (III-A1): pelvis sagittal (pitch)
    and coronal (roll), a transverse twist (yaw) mid-spine, thoracic sagittal and coronal; per leg a
    3-joint hip (roll, yaw, pitch, Poppy's hip_x, hip_z, hip_y order), 1 knee and a 2-joint ankle
    (pitch, roll). The real Acroban has 3 joints per ankle, but the experiment actuates 17 joints
    (IV-A1): 5 trunk + 2 x (3 hip + 1 knee + 2 ankle) = 17, so one ankle joint per leg is not used;
    the yaw (transverse) ankle joint, the one a walking gait needs least, is removed (welded).
  * Arms are passive (IV-A1: "Arms are passive and hold the trolley"): 2 shoulder joints and
    2 elbow joints per arm as the paper lists (III-A), with damping and a weak spring (a backdriven
    servo), no actuator. The head is fixed (not controlled in the experiment).
  * Servos: position servos (IV-A2 "Articulations are controlled in position"), compliant gains,
    torque limits of Dynamixel-class servos (Poppy: MX-28 3.1 N.m, MX-64 7.3 N.m): 7 N.m for the
    trunk, hips and knees (the load-bearing joints of a 5 kg robot), 3 N.m for the ankles.
    Armature 0.01 kg.m^2 (the reflected rotor inertia of a ~200:1 Dynamixel gearbox) and joint
    damping keep the 2 ms implicitfast integration stable. MuJoCo Menagerie's Robotis OP3 (the same
    servo class) uses armature 0.045, damping 1.08, kp 21, forcerange 5: the gains here are of that
    order.
  * The trolley (IV-A3): a wheeled baby walker with a handle at hand height. Its chassis moves in
    the plane (slide x, slide y, yaw): the wheels are drawn but not simulated as contacts (rolling
    contacts cost more than the robot itself); the driven wheels are a velocity servo on the x slide
    with a force limit, lateral wheel friction a damper on y and yaw. The controller that sets the
    wheel velocity, Vel = k [d(t0) - d(t)] + Vtarget, runs from the rollout loop
    (devlearn/attachments/trolley/controller.py): in MJCF every actuator or tendon would also push back on the
    robot. The hands hold the handle through `connect` constraints (ball joints); force sensors on
    the grips (added by the oracle) measure the hand forces.
  * Collisions: capsules and boxes, feet as boxes; robot-floor contacts for every segment (a fall
    touches the floor with the trunk), foot-foot contacts; no other self-collision. They are listed
    as explicit <pair>s (geoms themselves collide with nothing): the same contacts as the
    contype/conaffinity filter gave, without the broad phase (7 % of a step).
  * Numerics (benchmarks/fidelity.py compares them with the 2 ms model of benchmarks/reference/):
    a 4 ms step with implicitfast integration and the Newton solver; contacts keep their 5 ms time
    constant (solref), so MuJoCo's refsafe floor of two timesteps is disabled. At 4 ms the 200
    random gaits of every maturation case fall and travel as at 2 ms (no significant difference),
    for half the steps. 5 ms with 5 ms contacts is unstable (a standing robot slides 12 cm);
    5 ms with refsafe's 10 ms contacts shifts every distance by about 1 mm.
  * MJX's contact slots (read by the MJX backend only; MuJoCo's own stepping ignores numerics): the
    pairs below give 49 candidate contacts, and MJX reserves a slot and its constraint rows for each
    in every world. max_contact_points keeps the 16 deepest: at most 10 touch in any of 29,024
    states of 110 gaits (random gaits of four boxes, falls, learned gaits; benchmarks/mjx_contacts.py),
    and 1.5 times that, rounded up to a multiple of 4, keeps every touching contact in all of them,
    for 0.76-0.80 of the time per block on JAX's CPU at the same distances (benchmarks/results/gpu.md,
    "Contact slots"). The oracle option mjx_max_contacts overrides it.
-->
<mujoco model="acroban">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.004" integrator="implicitfast" solver="Newton" iterations="50" ls_iterations="20"
          cone="pyramidal">
    <flag refsafe="disable"/>
  </option>
  <size memory="4M"/>
  <custom>
    <numeric name="max_contact_points" data="16"/>
  </custom>
  <visual>
    <quality shadowsize="0"/>
    <global offwidth="1280" offheight="960" azimuth="130" elevation="-15"/>
    <headlight ambient="0.4 0.4 0.4" diffuse="0.6 0.6 0.6"/>
  </visual>

  <asset>
    <texture name="sky" type="skybox" builtin="gradient" rgb1="0.75 0.82 0.90" rgb2="0.35 0.40 0.50"
             width="256" height="256"/>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.70 0.70 0.68"
             width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="8 8"/>
    <material name="frame" rgba="0.20 0.22 0.26 1"/>
    <material name="servo" rgba="0.10 0.10 0.12 1"/>
    <material name="shell" rgba="0.93 0.93 0.90 1"/>
    <material name="trolley" rgba="0.85 0.35 0.20 1"/>
    <material name="wheel" rgba="0.15 0.15 0.15 1"/>
  </asset>

  <default>
    <joint armature="0.01" damping="0.6" limited="true"/>
    <!-- geoms collide only through the explicit <contact> pairs below -->
    <geom contype="0" conaffinity="0" condim="3" friction="0.9 0.02 0.001" material="shell"
          solref="0.005 1"/>
    <!-- a robot segment on the floor: MuJoCo's mix of the two geoms' parameters (max friction) -->
    <pair condim="3" friction="0.9 0.9 0.02 0.001 0.001" solref="0.005 1"/>
    <position ctrllimited="true" forcelimited="true"/>
    <default class="big">
      <joint damping="1.0"/>
      <position kp="20" forcerange="-7 7"/>
    </default>
    <default class="small">
      <joint damping="0.6"/>
      <position kp="25" forcerange="-3 3"/>
    </default>
    <default class="arm">
      <joint armature="0.002" damping="0.3" stiffness="1.0"/>
    </default>
    <default class="foot">
      <geom friction="1.0 0.02 0.001" material="servo"/>
      <pair condim="3" friction="1.0 1.0 0.02 0.001 0.001" solref="0.005 1"/>
    </default>
    <default class="trolley">
      <geom contype="0" conaffinity="0" material="trolley" mass="0"/>
    </default>
  </default>

  <worldbody>
    <light name="sun" pos="0 0 3" dir="0 0 -1" directional="true" castshadow="false"/>
    <geom name="floor" type="plane" size="0 0 0.05" material="floor"/>

    <!-- ========================== robot: pelvis is the root ========================== -->
    <body name="pelvis" pos="0 0 0.395">
      <freejoint name="root"/>
      <camera name="track" mode="trackcom" pos="0.6 -1.4 0.35" xyaxes="0.92 0.39 0 -0.08 0.19 0.98"/>
      <geom name="pelvis" type="box" size="0.035 0.065 0.03" mass="0.55"/>
      <site name="pelvis" pos="0 0 0" size="0.01"/>

      <!-- vertebral column: pelvis sagittal + coronal, mid-spine twist, thoracic sagittal + coronal -->
      <body name="lumbar" pos="0 0 0.04">
        <joint name="pelvis_pitch" class="big" axis="0 1 0" range="-0.6 0.6"/>
        <joint name="pelvis_roll" class="big" axis="1 0 0" range="-0.45 0.45"/>
        <geom name="lumbar" type="capsule" fromto="0 0 0 0 0 0.05" size="0.028" mass="0.30" material="servo"/>
        <body name="spine" pos="0 0 0.055">
          <joint name="spine_yaw" class="big" axis="0 0 1" range="-0.7 0.7"/>
          <geom name="spine" type="capsule" fromto="0 0 0 0 0 0.045" size="0.026" mass="0.30" material="servo"/>
          <body name="chest" pos="0 0 0.05">
            <joint name="chest_pitch" class="big" axis="0 1 0" range="-0.6 0.6"/>
            <joint name="chest_roll" class="big" axis="1 0 0" range="-0.45 0.45"/>
            <geom name="chest" type="box" pos="0 0 0.045" size="0.04 0.075 0.045" mass="0.75"/>
            <geom name="neck" type="capsule" fromto="0 0 0.09 0 0 0.105" size="0.012" mass="0.03" material="servo"/>
            <geom name="head" type="sphere" pos="0.005 0 0.13" size="0.035" mass="0.30"/>
            <site name="head" pos="0.005 0 0.13" size="0.01"/>
            <site name="chest" pos="0 0 0.045" size="0.01"/>

            <!-- passive arms reaching the trolley handle: shoulder pitch+roll, elbow pitch+yaw -->
            <body name="l_upper_arm" pos="0 0.09 0.075">
              <joint name="l_shoulder_pitch" class="arm" axis="0 1 0" range="-2.5 1.2"/>
              <joint name="l_shoulder_roll" class="arm" axis="1 0 0" range="-0.4 1.2"/>
              <geom name="l_upper_arm" type="capsule" fromto="0 0 0 0.02 0.005 -0.12" size="0.018" mass="0.16"/>
              <body name="l_forearm" pos="0.02 0.005 -0.12">
                <joint name="l_elbow_pitch" class="arm" axis="0 1 0" range="-2.2 0.3"/>
                <joint name="l_elbow_yaw" class="arm" axis="0.96 0 -0.28" range="-1.0 1.0"/>
                <geom name="l_forearm" type="capsule" fromto="0 0 0 0.12 0.005 -0.035" size="0.015" mass="0.12"/>
                <site name="l_hand" pos="0.12 0.005 -0.035" size="0.012"/>
              </body>
            </body>
            <body name="r_upper_arm" pos="0 -0.09 0.075">
              <joint name="r_shoulder_pitch" class="arm" axis="0 1 0" range="-2.5 1.2"/>
              <joint name="r_shoulder_roll" class="arm" axis="1 0 0" range="-1.2 0.4"/>
              <geom name="r_upper_arm" type="capsule" fromto="0 0 0 0.02 -0.005 -0.12" size="0.018" mass="0.16"/>
              <body name="r_forearm" pos="0.02 -0.005 -0.12">
                <joint name="r_elbow_pitch" class="arm" axis="0 1 0" range="-2.2 0.3"/>
                <joint name="r_elbow_yaw" class="arm" axis="0.96 0 -0.28" range="-1.0 1.0"/>
                <geom name="r_forearm" type="capsule" fromto="0 0 0 0.12 -0.005 -0.035" size="0.015" mass="0.12"/>
                <site name="r_hand" pos="0.12 -0.005 -0.035" size="0.012"/>
              </body>
            </body>
          </body>
        </body>
      </body>

      <!-- legs: hip roll, yaw, pitch; knee; ankle pitch, roll -->
      <body name="l_hip" pos="0 0.045 -0.03">
        <joint name="l_hip_roll" class="big" axis="1 0 0" range="-0.5 0.7"/>
        <geom name="l_hip" type="sphere" size="0.02" mass="0.12" material="servo"/>
        <body name="l_hip_link" pos="0 0 0">
          <joint name="l_hip_yaw" class="big" axis="0 0 1" range="-0.7 0.7"/>
          <geom name="l_hip_link" type="sphere" size="0.015" mass="0.08" material="servo"/>
          <body name="l_thigh" pos="0 0 0">
            <joint name="l_hip_pitch" class="big" axis="0 1 0" range="-1.6 1.0"/>
            <geom name="l_thigh" type="capsule" fromto="0 0 -0.01 0 0 -0.15" size="0.025" mass="0.40"/>
            <body name="l_shin" pos="0 0 -0.16">
              <joint name="l_knee" class="big" axis="0 1 0" range="-0.02 2.0"/>
              <geom name="l_shin" type="capsule" fromto="0 0 -0.01 0 0 -0.15" size="0.022" mass="0.30"/>
              <body name="l_ankle" pos="0 0 -0.16">
                <joint name="l_ankle_pitch" class="small" axis="0 1 0" range="-0.9 0.9"/>
                <geom name="l_ankle" type="sphere" size="0.015" mass="0.06" material="servo"/>
                <body name="l_foot" pos="0 0 0">
                  <joint name="l_ankle_roll" class="small" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="l_foot" class="foot" type="box" pos="0.015 0 -0.035" size="0.06 0.035 0.01" mass="0.16"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="r_hip" pos="0 -0.045 -0.03">
        <joint name="r_hip_roll" class="big" axis="1 0 0" range="-0.7 0.5"/>
        <geom name="r_hip" type="sphere" size="0.02" mass="0.12" material="servo"/>
        <body name="r_hip_link" pos="0 0 0">
          <joint name="r_hip_yaw" class="big" axis="0 0 1" range="-0.7 0.7"/>
          <geom name="r_hip_link" type="sphere" size="0.015" mass="0.08" material="servo"/>
          <body name="r_thigh" pos="0 0 0">
            <joint name="r_hip_pitch" class="big" axis="0 1 0" range="-1.6 1.0"/>
            <geom name="r_thigh" type="capsule" fromto="0 0 -0.01 0 0 -0.15" size="0.025" mass="0.40"/>
            <body name="r_shin" pos="0 0 -0.16">
              <joint name="r_knee" class="big" axis="0 1 0" range="-0.02 2.0"/>
              <geom name="r_shin" type="capsule" fromto="0 0 -0.01 0 0 -0.15" size="0.022" mass="0.30"/>
              <body name="r_ankle" pos="0 0 -0.16">
                <joint name="r_ankle_pitch" class="small" axis="0 1 0" range="-0.9 0.9"/>
                <geom name="r_ankle" type="sphere" size="0.015" mass="0.06" material="servo"/>
                <body name="r_foot" pos="0 0 0">
                  <joint name="r_ankle_roll" class="small" axis="1 0 0" range="-0.5 0.5"/>
                  <geom name="r_foot" class="foot" type="box" pos="0.015 0 -0.035" size="0.06 0.035 0.01" mass="0.16"/>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
    </body>

    <!-- ========================== trolley (baby walker) ========================== -->
    <body name="trolley" pos="0 0 0">
      <joint name="trolley_x" type="slide" axis="1 0 0" limited="false" damping="0" armature="0"/>
      <joint name="trolley_y" type="slide" axis="0 1 0" limited="false" damping="30" armature="0"/>
      <joint name="trolley_yaw" type="hinge" axis="0 0 1" pos="0.27 0 0" limited="false" damping="3" armature="0"/>
      <inertial pos="0.27 0 0.2" mass="2.0" diaginertia="0.03 0.03 0.04"/>
      <!-- chassis, uprights and handle at hand height (x = 0.14 m, z = 0.46 m) -->
      <geom class="trolley" type="capsule" fromto="0.10 0.18 0.04 0.42 0.18 0.04" size="0.012"/>
      <geom class="trolley" type="capsule" fromto="0.10 -0.18 0.04 0.42 -0.18 0.04" size="0.012"/>
      <geom class="trolley" type="capsule" fromto="0.42 0.18 0.04 0.42 -0.18 0.04" size="0.012"/>
      <geom class="trolley" type="capsule" fromto="0.12 0.18 0.04 0.14 0.16 0.459" size="0.010"/>
      <geom class="trolley" type="capsule" fromto="0.12 -0.18 0.04 0.14 -0.16 0.459" size="0.010"/>
      <geom class="trolley" type="capsule" fromto="0.14 0.16 0.46 0.14 -0.16 0.46" size="0.010"/>
      <geom class="trolley" type="cylinder" pos="0.10 0.20 0.03" euler="1.5708 0 0" size="0.03 0.008" material="wheel"/>
      <geom class="trolley" type="cylinder" pos="0.10 -0.20 0.03" euler="1.5708 0 0" size="0.03 0.008" material="wheel"/>
      <geom class="trolley" type="cylinder" pos="0.42 0.20 0.03" euler="1.5708 0 0" size="0.03 0.008" material="wheel"/>
      <geom class="trolley" type="cylinder" pos="0.42 -0.20 0.03" euler="1.5708 0 0" size="0.03 0.008" material="wheel"/>
      <!-- W: the front wheel point of the paper's controller (IV-A3) -->
      <site name="front_wheel" pos="0.42 0 0.03" size="0.01"/>
      <!-- grips: welded to the handle, the hands are connected to them; force sensors read the hand forces -->
      <body name="l_grip" pos="0.14 0.095 0.46">
        <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
        <site name="l_grip" size="0.012"/>
      </body>
      <body name="r_grip" pos="0.14 -0.095 0.46">
        <inertial pos="0 0 0" mass="0.01" diaginertia="1e-6 1e-6 1e-6"/>
        <site name="r_grip" size="0.012"/>
      </body>
    </body>
  </worldbody>

  <contact>
    <!-- every robot segment on the floor (a fall touches it with the trunk), the soles, sole on sole -->
    <pair geom1="floor" geom2="pelvis"/>
    <pair geom1="floor" geom2="lumbar"/>
    <pair geom1="floor" geom2="spine"/>
    <pair geom1="floor" geom2="chest"/>
    <pair geom1="floor" geom2="neck"/>
    <pair geom1="floor" geom2="head"/>
    <pair geom1="floor" geom2="l_upper_arm"/>
    <pair geom1="floor" geom2="l_forearm"/>
    <pair geom1="floor" geom2="r_upper_arm"/>
    <pair geom1="floor" geom2="r_forearm"/>
    <pair geom1="floor" geom2="l_hip"/>
    <pair geom1="floor" geom2="l_hip_link"/>
    <pair geom1="floor" geom2="l_thigh"/>
    <pair geom1="floor" geom2="l_shin"/>
    <pair geom1="floor" geom2="l_ankle"/>
    <pair geom1="floor" geom2="r_hip"/>
    <pair geom1="floor" geom2="r_hip_link"/>
    <pair geom1="floor" geom2="r_thigh"/>
    <pair geom1="floor" geom2="r_shin"/>
    <pair geom1="floor" geom2="r_ankle"/>
    <pair class="foot" geom1="floor" geom2="l_foot"/>
    <pair class="foot" geom1="floor" geom2="r_foot"/>
    <pair class="foot" geom1="l_foot" geom2="r_foot"/>
  </contact>

  <equality>
    <!-- the hands hold the handle: ball joints closing the loops robot - trolley -->
    <connect name="l_hand" site1="l_hand" site2="l_grip"/>
    <connect name="r_hand" site1="r_hand" site2="r_grip"/>
  </equality>

  <actuator>
    <position name="pelvis_pitch" class="big" joint="pelvis_pitch" ctrlrange="-0.6 0.6"/>
    <position name="pelvis_roll" class="big" joint="pelvis_roll" ctrlrange="-0.45 0.45"/>
    <position name="spine_yaw" class="big" joint="spine_yaw" ctrlrange="-0.7 0.7"/>
    <position name="chest_pitch" class="big" joint="chest_pitch" ctrlrange="-0.6 0.6"/>
    <position name="chest_roll" class="big" joint="chest_roll" ctrlrange="-0.45 0.45"/>
    <position name="l_hip_roll" class="big" joint="l_hip_roll" ctrlrange="-0.5 0.7"/>
    <position name="r_hip_roll" class="big" joint="r_hip_roll" ctrlrange="-0.7 0.5"/>
    <position name="l_hip_yaw" class="big" joint="l_hip_yaw" ctrlrange="-0.7 0.7"/>
    <position name="r_hip_yaw" class="big" joint="r_hip_yaw" ctrlrange="-0.7 0.7"/>
    <position name="l_hip_pitch" class="big" joint="l_hip_pitch" ctrlrange="-1.6 1.0"/>
    <position name="r_hip_pitch" class="big" joint="r_hip_pitch" ctrlrange="-1.6 1.0"/>
    <position name="l_knee" class="big" joint="l_knee" ctrlrange="-0.02 2.0"/>
    <position name="r_knee" class="big" joint="r_knee" ctrlrange="-0.02 2.0"/>
    <position name="l_ankle_pitch" class="small" joint="l_ankle_pitch" ctrlrange="-0.9 0.9"/>
    <position name="r_ankle_pitch" class="small" joint="r_ankle_pitch" ctrlrange="-0.9 0.9"/>
    <position name="l_ankle_roll" class="small" joint="l_ankle_roll" ctrlrange="-0.5 0.5"/>
    <position name="r_ankle_roll" class="small" joint="r_ankle_roll" ctrlrange="-0.5 0.5"/>
    <!-- the trolley's driven wheels: a velocity servo along x; its command comes from trolley.py -->
    <velocity name="trolley_drive" joint="trolley_x" kv="60" ctrlrange="-0.5 0.5" forcerange="-8 8"
              ctrllimited="true" forcelimited="true"/>
  </actuator>

</mujoco>
