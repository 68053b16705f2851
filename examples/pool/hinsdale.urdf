<?xml version="1.0"?>
<!-- The Reach Alpha 5 of the Hinsdale pool trials (Kolano, Palmer and Davidson, "The Coupling Effect:
     Experimental Validation of the Fusion of Fossen and Featherstone to Simulate UVMS Dynamics in Julia",
     arXiv:2209.13577; data and rig description: github.com/hkolano/UVMS-SysID-with-EAs, MIT, see
     examples/pool/data/LICENSE). Numbers read from the experimenters' rig description
     (urdf/blue_rov_hardware_fixedjaw.urdf and src/julia-sim/ConfigFiles/MagicNumAlpha.jl):
     - kinematics: their joint origins (rpy 1.57075 and 3.1415 there are pi/2 and pi here); joint names are
       the Reach axes the pool's joint-state files record (axis_e base, axis_d shoulder, axis_c elbow,
       axis_b wrist). Their joint zero is not Reach's: base = axis_e - 3.07, wrist = axis_b - 2.879; the
       [log] table of hinsdale.hydro.toml maps the recorded columns accordingly.
     - masses: the "Actual" values of their URDF comments (0.194, 0.429, 0.115, 0.333 kg; the URDF's mass
       values add an added mass, which this project models separately); centres of mass: MagicNumAlpha.jl;
       inertias: their URDF tensors scaled by actual / (actual + added) mass (approximate; the slow pool
       moves barely feel them).
     - the jaw is fixed in these trials and axis_a (the jaw) is not a joint here; the wrist's 0.333 kg and
       0.155 L include the jaws, as in the experimenters' gravity and buoyancy model (their separate 0.05 kg
       "jaw" entry is not applied there, nor here).
     - the arm's base module (0.341 kg, 0.202 L) is fixed to the vehicle: it is a [[vehicle.body]] of the
       sidecar, not an inertial of this file (the loader ignores masses that do not move with a joint).
     Volumes and centres of buoyancy are in the sidecar. -->
<robot name="hinsdale_alpha5">
  <link name="arm_base"/>
  <link name="shoulder">
    <inertial><origin xyz="0.005 -0.001 0.016"/><mass value="0.194"/>
      <inertia ixx="1.68e-04" ixy="4.3e-06" ixz="4.64e-05" iyy="1.89e-04" iyz="2.6e-06" izz="5.76e-05"/></inertial>
    <collision><origin xyz="0 0 0.010"/><geometry><cylinder length="0.066" radius="0.020"/></geometry></collision>
  </link>
  <joint name="axis_e" type="revolute"><parent link="arm_base"/><child link="shoulder"/>
    <origin xyz="0 0 0"/><axis xyz="0 0 1"/><limit effort="9.0" lower="-3.0543" upper="3.0543" velocity="0.5236"/></joint>
  <link name="upper_arm">
    <inertial><origin xyz="0.073 0 0"/><mass value="0.429"/>
      <inertia ixx="5.92e-05" ixy="-5.18e-05" ixz="-6.8e-06" iyy="3.3407e-03" iyz="0" izz="3.3564e-03"/></inertial>
    <collision><origin rpy="0 1.5707963 -0.27075" xyz="0.075 0 0"/><geometry><cylinder length="0.145" radius="0.020"/></geometry></collision>
  </link>
  <joint name="axis_d" type="revolute"><parent link="shoulder"/><child link="upper_arm"/>
    <origin rpy="1.5707963267948966 1.3 0" xyz="0.020 0 0.046"/><axis xyz="0 0 1"/>
    <limit effort="9.0" lower="0.0" upper="3.4907" velocity="0.5236"/></joint>
  <link name="forearm">
    <inertial><origin xyz="0.017 -0.026 -0.002"/><mass value="0.115"/>
      <inertia ixx="9.94e-05" ixy="-4.77e-05" ixz="-7.8e-07" iyy="4.85e-05" iyz="0" izz="1.275e-04"/></inertial>
    <collision><origin xyz="0 0 0"/><geometry><cylinder length="0.040" radius="0.020"/></geometry></collision>
  </link>
  <joint name="axis_c" type="revolute"><parent link="upper_arm"/><child link="forearm"/>
    <origin rpy="3.141592653589793 0 1.3" xyz="0.15 0 0"/><axis xyz="0 0 1"/>
    <limit effort="9.0" lower="0.0" upper="3.4907" velocity="0.5236"/></joint>
  <link name="wrist">
    <inertial><origin xyz="0 0 -0.098"/><mass value="0.333"/>
      <inertia ixx="3.665e-03" ixy="-1.2e-06" ixz="-2.4e-06" iyy="3.680e-03" iyz="0" izz="4.71e-05"/></inertial>
    <collision><origin xyz="0 0 -0.070"/><geometry><cylinder length="0.140" radius="0.020"/></geometry></collision>
  </link>
  <joint name="axis_b" type="revolute"><parent link="forearm"/><child link="wrist"/>
    <origin rpy="-1.5707963267948966 0 0" xyz="0.020 0 0"/><axis xyz="0 0 1"/>
    <limit effort="5.0" lower="-2.8798" upper="2.8798" velocity="0.8727"/></joint>
</robot>
