"""Forward hooks on a list of modules, removed on exit (also on an exception): what the Recorder
and the Steering share. A subclass sets `modules`, `_handles = []` and `_hook(position)`, the hook
of the module at that position."""


class ForwardHooks:
    _what = "hooks"  # for the message of a second attach

    def attach(self):
        if self._handles:
            raise RuntimeError(f"the {self._what} are attached already")
        try:
            for position, module in enumerate(self.modules):
                self._handles.append(module.register_forward_hook(self._hook(position)))
        except BaseException:
            self.detach()
            raise
        return self

    def detach(self):
        while self._handles:
            self._handles.pop().remove()

    def __enter__(self):
        return self.attach()

    def __exit__(self, *exc):
        self.detach()
        return False
