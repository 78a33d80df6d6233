"""A camera for the simulator: renders what the robot's webcam sees, so the real marker detector
runs in the loop (SPEC 6). Pure numpy + OpenCV, no ROS; the camera is camera.model's
CameraModel, the one the detector reads the frames with.

Scene (all static, seeded): the floor (z = 0, tiled, stained), one wall behind each station that
stands against one (the plane ``wall_gap`` behind its face, with posters, sockets and a skirting
board; none behind a free-standing station; room.check_room makes it the room's wall there), each
station as a grey box (its body from config/stations.yaml: ``face_width`` x ``depth`` x
``height``) whose face carries its markers, each a white quiet zone around the dictionary's
black-bordered pattern (``marker_size`` is the black square's side, as in stations.yaml), and the
caller's other bodies (``render(bodies=...)``, ``occlusion.Prism``: other robots, a person) as
flat grey prisms. Bodies are painted far to near (``occlusion.paint_order``): a body nearer than
a face hides it (``bodies``).
Lighting is a world-space gain + gradient; the camera adds vignetting, an exposure
curve (gain, gamma, saturation at 255), motion blur and sensor noise.

How a frame is made (``renderer.CameraRenderer.render``), cheap where it may be and exact where
the detector looks:
1. ``background``: at 1/``background_scale`` resolution by ray casting (floor, walls), the
   bodies (station boxes and the others) drawn over it far to near, motion-blurred there, scaled
   up (and cached while the camera pose and the bodies do not change);
2. ``faces``: per station in front of the camera, its face (one plane: grey face + markers)
   warped with ``cv2.warpPerspective`` from a texture pyramid (``textures``) whose texels are
   exact area averages of the face pattern (box-filtered, so no aliasing), into the image region
   the face covers only, supersampled ``supersample`` x and reduced with INTER_AREA; then bent by
   the lens distortion (``cv2.remap`` with the precomputed undistortion map), motion-blurred,
   alpha-composited; a body after a face in the painting order whose image meets the face's is
   painted over it at full resolution (``bodies``: coverage as alpha, motion-blurred, composited);
3. ``effects``: vignetting, exposure curve, then gaussian + shot-like noise
   (sigma^2 = noise_sigma^2 + shot_noise * value, in output grey levels).
What the nearest face hides (all of the frame close to the station) is left out of steps 1-2:
the frame is the same, only cheaper. ``render(gray=True)`` makes the grey frame a detector
would make of the BGR one; ``render(region=...)`` only the pixels of a region (those the
detector will search: sim/rendered_camera.py), bit for bit as in the whole frame.

Motion blur: the image is the mean over the exposure ``[t - exposure_time, t]``; the caller
passes the camera pose at ``t - exposure_time`` and the blur is a line kernel along the image
motion of the visible markers' centres between the two poses (the same kernel everywhere).

Randomness: the textures come from ``seed``; the per-frame noise from a generator seeded with
``seed + 1`` (noise is drawn from a precomputed pool of gaussian samples at a random offset, so
a frame costs no random-number generation). Same seed, same calls: the same images.

Modules: ``params`` (RenderParams and the node's parameters), ``scene`` (geometry, light),
``textures``, ``background``, ``faces``, ``bodies``, ``effects``, ``renderer``.
"""
