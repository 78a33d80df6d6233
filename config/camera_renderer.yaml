# Parameters of nodes/camera_renderer, the simulator's webcam (SPEC 6): it renders the station's
# markers so the real marker detector runs in the loop. Load at the root namespace (the top-level
# key is the node's private namespace), like config/simulation.yaml. Every parameter is checked
# at start-up; a wrong or misspelt one stops the node with its name. "sim s" is simulated time.
# Grey levels are of the 8-bit output image; reflectances are linear (0 black .. 1 white).
#
# Generated from the parameter dataclasses by `python3 -m leela_docking.params.config_files --write`:
# change a default there, not here (leela_docking/params/config_files.py names the classes).

camera_renderer:
  # stations_file: set by the launch file (default: this package's config/stations.yaml)
  rate: 14.0                     # Hz (sim), frame rate (thesis: 14 Hz webcam)
  encoding: bgr8                 # bgr8 (a webcam) or mono8
  map_frame: map                 # the simulator's map -> base_link is the ground truth
  base_frame: base_link
  camera_frame: camera_optical_frame
  camera_info_file: ""           # "" = this package's config/camera_info.yaml (as the detector's)
  # The real camera sits a little off its calibrated mount: one error per run, drawn from these
  # sigmas (as fake_marker's camera/mount_*); it shows as lateral error at contact.
  mount_yaw_error_deg: 0.5       # deg, sigma of the camera's yaw off the nominal mount
  mount_lateral_error: 0.002     # m, sigma of its sideways offset
  mount_seed: 0                  # 1, seed of the mount error drawn once at start
  render:
    # Markers: "" draws each station's own dictionary (config/stations.yaml), which the detector
    # reads too; a cv2.aruco name here overrides it for experiments.
    dictionary: ""                 # cv2.aruco dictionary; "" = each station's own
    marker_border_bits: 1          # cells, black border of each marker pattern
    quiet_zone: 0.01               # m, white margin around each marker's (50 mm) black square
    # The stations' boxes (face_width x depth x height) and the walls behind them (wall_gap) are
    # each station's own, in config/stations.yaml.
    face_reflectance: 0.35         # 1, station face and body (grey)
    marker_white: 0.85             # 1, paper white
    marker_black: 0.04             # 1, printed black
    clutter: 14                    # 1, number of posters, sockets, boxes, stains, papers and cables
                                   #   painted on the walls and the floor
    seed: 0                        # 1, textures; the per-frame noise uses seed + 1
    # Light: illumination = light_gain * (1 + gradient . p), p in the map (m).
    light_gain: 1.0                # 1, global illumination (with the exposure: > 1 saturates whites)
    light_gradient_x: 0.05         # 1/m, relative change of illumination along map x
    light_gradient_y: -0.08        # 1/m, ... along map y
    light_gradient_z: -0.15        # 1/m, ... with height: darker up the wall (lamps, desk shadows)
    vignetting: 0.25               # 1, relative light loss at the image corners
    gamma: 2.2                     # 1, output = 255 * (light * reflectance)^(1/gamma), clipped at 255
    # Motion blur: the frame integrates the exposure; at 0.15 rad/s a 20 ms exposure smears 4 px.
    exposure_time: 0.02            # s, motion blur integrates over this
    # Sensor noise, sigma^2 = noise_sigma^2 + shot_noise * grey level.
    noise_sigma: 2.0               # grey levels, gaussian (read) noise
    shot_noise: 0.06               # grey levels, variance added per grey level of signal
    # Cost: the face region only is rendered finely; the background at 1/background_scale.
    supersample: 2                 # 1, subsamples per pixel side (face region, then averaged)
                                   #   while the markers are small ...
    supersample_below: 50.0        # px, ... i.e. while the largest marker side is shorter than this
    background_scale: 2            # 1, background rendered at 1/scale resolution
