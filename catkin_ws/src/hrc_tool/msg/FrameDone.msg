# A world-camera frame finished by one stage of the simulated station: sim_camera (rendered and published)
# or perception (processed, or refused). robot_sim's clock gate holds sim time on these (config/sim.yaml).
Header header        # the image's header: stamp = the sim time the image shows, frame_id = its camera frame
float64 wall_s       # wall-clock seconds the stage spent on the frame (render + publish, or detection)
# The camera's schedule, set by sim_camera (0 from other stages): frame k shows sim time k / rate_hz and is
# published before sim time passes (k + latency_frames) / rate_hz.
float64 rate_hz
uint32 latency_frames
