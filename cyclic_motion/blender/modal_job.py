"""Long operators as a generator of progress: modal in the UI, to the end in background mode.

A subclass defines ``job(context)``, a generator of ``(fraction, message)``
whose last item has fraction 1.0 and the closing message, and may define
``cancelled(context)`` returning the warning to report after ESC (the default:
nothing was changed, which holds when the job stores its result only at the end).
"""

import time

from ..core.errors import CyclicMotionError


class ModalJob:
    """Mixin for a :class:`bpy.types.Operator` (``execute``, ``invoke``, ``modal``)."""

    #: Seconds of work per timer tick: a few steps per tick keep the UI responsive.
    slice_seconds = 0.05
    label = "Working"

    def job(self, context):  # pragma: no cover - defined by subclasses
        raise NotImplementedError

    def cancelled(self, context):
        return "cancelled; nothing was changed"

    def validate(self, context):
        """Validate before starting (raise CyclicMotionError); nothing by default.

        Not ``check``: that name is :meth:`bpy.types.Operator.check`, Blender's redraw hook.
        """

    def execute(self, context):
        # Background mode and scripts have no event loop for a modal: run the same steps.
        try:
            message = ""
            for fraction, message in self.job(context):
                print(f"{self.bl_idname}: {100 * fraction:5.1f}% {message}")
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        self.report({"INFO"}, message)
        return {"FINISHED"}

    def invoke(self, context, event):
        try:
            self.validate(context)
            self._steps = self.job(context)
        except CyclicMotionError as exc:
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        wm = context.window_manager
        wm.progress_begin(0, 100)
        self._timer = wm.event_timer_add(0.01, window=context.window)
        wm.modal_handler_add(self)
        return {"RUNNING_MODAL"}

    def _end(self, context):
        context.window_manager.event_timer_remove(self._timer)
        context.window_manager.progress_end()
        context.workspace.status_text_set(None)

    def modal(self, context, event):
        if event.type == "ESC":
            self._steps.close()  # stops between steps, never inside one
            self._end(context)
            self.report({"WARNING"}, f"{self.label} {self.cancelled(context)}")
            return {"CANCELLED"}
        if event.type != "TIMER":
            return {"PASS_THROUGH"}
        tic = time.perf_counter()
        try:
            while time.perf_counter() - tic < self.slice_seconds:
                fraction, message = next(self._steps)
                context.window_manager.progress_update(int(100 * fraction))
                context.workspace.status_text_set(f"{self.label}: {message}  (Esc to cancel)")
                if fraction >= 1.0:
                    self._end(context)
                    self.report({"INFO"}, message)
                    return {"FINISHED"}
        except StopIteration:
            self._end(context)
            return {"FINISHED"}
        except CyclicMotionError as exc:
            self._end(context)
            self.report({"ERROR"}, str(exc))
            return {"CANCELLED"}
        return {"RUNNING_MODAL"}
