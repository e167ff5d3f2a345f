"""One object per training method (`method` is the base they share), registered once in
`registry`: the list of method ids everything else derives from."""
