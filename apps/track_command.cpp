// track command: written in the tracking step
