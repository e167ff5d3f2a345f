"""What the rest of gc_lib stands on, about the machine rather than the algorithm: files written
atomically (`durable`) and one CPU core per training process (`threads`)."""
