# The learned goal localiser (ignav.localize.learned): ColumnNet's per-column depth and descriptors
# under the geometric localiser's rigid fit. Its camera must be the sim's and the one its weights
# were trained for (their manifest.json). Its own settings and defaults are LearnedConfig's fields;
# override one with a plus, e.g. `+localizer.verify_max=0.06`.
name: learned
camera:
  width: ${sim.width}
  height: ${sim.height}
  hfov_deg: ${sim.hfov_deg}
  camera_height: ${sim.camera_height}
weights: ignav:localizers/column_net_gridhouse   # ignav:<path> = a directory under ignav/assets/
