# apps: firmware programs built from core and one board.
add_subdirectory(drive)
add_subdirectory(selftest)
