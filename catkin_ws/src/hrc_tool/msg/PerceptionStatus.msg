# Perception node health, published at status_rate_hz.
Header header
bool published              # /workpieces/poses has been published (every WP seen once)
uint32 frames               # images processed
uint32 bad_frames           # images refused (bad encoding, size, CameraInfo, ...)
string last_error           # empty when none
float64 last_error_age_s    # s since last_error; -1 when none
WorkpieceStatus[] workpieces
