"""Human side: skeleton frames, session files, playback, motion models, the simulated participant."""
