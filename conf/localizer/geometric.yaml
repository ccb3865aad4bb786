# The training-free GridHouse goal localiser (ignav.localize.geometric). Its camera must be the
# sim's. Its own settings and their defaults are GeometricConfig's fields, stated there once;
# override one with a plus, e.g. `+localizer.verify_max=0.05`.
name: geometric
camera:
  width: ${sim.width}
  height: ${sim.height}
  hfov_deg: ${sim.hfov_deg}
  camera_height: ${sim.camera_height}
