<!-- planar_arm.xml changed: range:elbow:0.5 (tasks.body_change) -->
<mujoco model="planar_arm">
  <compiler angle="degree" autolimits="true" />

  
  <option timestep="0.002" integrator="implicitfast">
    <flag contact="disable" />
  </option>

  
  <visual>
    <global offwidth="1024" offheight="1024" />
    <headlight diffuse="0.4 0.4 0.4" ambient="0.3 0.3 0.3" specular="0 0 0" />
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" width="512" height="512" rgb1="0.25 0.27 0.3" rgb2="0.3 0.32 0.35" />
    
    <material name="floor" texture="grid" texrepeat="4 4" reflectance="0" />
    <material name="limb" rgba="0.55 0.6 0.7 1" />
    <material name="joint" rgba="0.2 0.22 0.25 1" />
    
    <material name="hand" rgba="0.9 0.1 0.1 1" />
    <material name="target" rgba="0.1 0.8 0.1 1" />
  </asset>

  <default>
    <default class="arm">
      
      <joint type="hinge" axis="0 0 1" limited="true" />
      
      <geom type="capsule" size="0.04" material="limb" contype="0" conaffinity="0" />

      
      <default class="shoulder">
        <joint range="-60 150" damping="1280" />
        <position kp="25600" inheritrange="1" />
      </default>
      <default class="elbow">
        <joint range="0 150" damping="320" />
        <position kp="6400" inheritrange="1" />
      </default>
      <default class="wrist">
        <joint range="-10 150" damping="16" />
        <position kp="320" inheritrange="1" />
      </default>
    </default>

    <default class="marker">
      <site type="sphere" group="0" />
    </default>
  </default>

  <worldbody>
    
    <light name="overhead" pos="0 0 10" dir="0 0 -1" directional="true" castshadow="false" diffuse="0.4 0.4 0.4" specular="0 0 0" />
    
    <camera name="overhead" pos="0 0 10" fovy="45" />

    
    <geom name="floor" type="plane" size="4 4 0.1" material="floor" contype="0" conaffinity="0" />

    
    <body name="base" pos="0 0 0.04" childclass="arm">
      
      <geom name="base" type="cylinder" size="0.12 0.04" material="joint" />

      <body name="upper_arm">
        <joint name="shoulder" class="shoulder" />
        <geom name="upper_arm" fromto="0 0 0 1.4 0 0" mass="1.4" />

        
        <body name="forearm" pos="1.4 0 0">
          <joint name="elbow" class="elbow" range="37.5 112.5" />
          <geom name="elbow" type="cylinder" size="0.07 0.04" material="joint" mass="0" />
          <geom name="forearm" fromto="0 0 0 1.4 0 0" mass="1.4" />

          
          <body name="hand_limb" pos="1.4 0 0">
            <joint name="wrist" class="wrist" />
            <geom name="wrist" type="cylinder" size="0.07 0.04" material="joint" mass="0" />
            <geom name="hand_limb" fromto="0 0 0 0.8 0 0" mass="0.8" />
            
            <site name="hand" class="marker" pos="0.8 0 0.05" size="0.06" material="hand" />
          </body>
        </body>
      </body>
    </body>

    
    
    <body name="target" mocap="true" pos="2 0 0.01">
      <site name="target" class="marker" size="0.05" material="target" />
    </body>
  </worldbody>

  <actuator>
    
    <position name="shoulder" joint="shoulder" class="shoulder" />
    <position name="elbow" joint="elbow" class="elbow" ctrlrange="0.6544984694978736 1.9634954084936207" ctrllimited="true" />
    <position name="wrist" joint="wrist" class="wrist" />
  </actuator>
</mujoco>
