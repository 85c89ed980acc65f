<mujoco model="aav"/>
