"""What the rest of gc_lib stands on, about the machine rather than the algorithm: files written
atomically (`durable`), one CPU core per training process (`threads`), and the code version
and machine runs record (`code_version`, `host`)."""
