"""Task environments, registered as robot_envs/<Name>-v0 by `import robot_envs`."""
