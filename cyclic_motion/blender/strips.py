"""Video Sequencer strips across Blender versions (5.x renamed the handle properties)."""


def strip_start(strip):
    """int: first scene frame the strip shows (``left_handle`` in 5.x, ``frame_final_start`` before)."""
    return int(strip.left_handle if hasattr(strip, "left_handle") else strip.frame_final_start)


def strip_length(strip):
    """int: number of frames the strip shows (``duration`` in 5.x, ``frame_final_duration`` before)."""
    return int(strip.duration if hasattr(strip, "duration") else strip.frame_final_duration)
