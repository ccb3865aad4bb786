# The training-free GridHouse goal localiser (ignav.localize.geometric; settings:
# ignav.localize.geometric.GeometricConfig, chosen on val-split pairs). Its camera must be the sim's.
name: geometric
camera:
  width: ${sim.width}
  height: ${sim.height}
  hfov_deg: ${sim.hfov_deg}
  camera_height: ${sim.camera_height}
candidates: 3
match_max: 0.06
verify_max: 0.04
depth_tol: 0.08
contradiction_weight: 1.0
refine_iters: 2
min_inliers: 6
features_full: 16
floor_weight: 1.0
