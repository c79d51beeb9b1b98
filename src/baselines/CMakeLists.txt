# Baselines of the paper's comparison, each a library of its own beside the core (the core never
# depends on them).
add_subdirectory(bvtr)
