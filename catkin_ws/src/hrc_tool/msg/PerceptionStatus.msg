# Perception node health, published at status_rate_hz.
Header header
bool published              # /workpieces/poses has been published (every WP seen once, or restored)
uint32 frames               # images processed
uint32 bad_frames           # images refused (bad encoding, size, CameraInfo, ...)
float64 last_frame_age_s    # s since the last image was processed; -1 when none yet
string last_error           # empty when none
float64 last_error_age_s    # s since last_error; -1 when none
WorkpieceStatus[] workpieces
int32[] duplicate_tag_ids     # tag ids seen more than once in one image within estimator/stale_after_s (copies ignored)
