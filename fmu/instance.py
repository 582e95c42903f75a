"""One live FMU instance: FMPy's low-level classes, every status code checked.

:class:`FMUInstance` loads the binary of an unpacked FMU (FMI 2.0 or 3.0,
co-simulation or model exchange) and instantiates and initializes it; values
move through :mod:`fmu.channels`. Loading the binary runs the FMU's code
(its library constructors), so nothing that only checks a diagram makes one.
Each FMI call goes through :meth:`FMUInstance.call` (or checks its status): a
status above Warning (or a NULL instance) raises :class:`~fmu.errors.FMUError`
naming the FMU file, the call and the status, with the FMU's last log messages.
"""

from __future__ import annotations

import os
from collections import deque
from collections.abc import Callable
from ctypes import byref
from typing import Any

from fmpy import calloc, free
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.fmi3 import FMU3Model, FMU3Slave
from fmpy.logging import addLoggerProxy
from fmpy.model_description import ModelDescription

from fmu.errors import FMUError, FMUFileError, status_label

#: Log messages of the FMU kept for error messages.
LOG_KEPT = 8


class FMUInstance:
    """An instance of an unpacked FMU, created by :meth:`instantiate`, gone after :meth:`free`.

    Parameters
    ----------
    label
        The FMU's file name, for messages.
    md
        Its model description.
    folder
        Where it is unpacked.
    interface
        ``"CoSimulation"`` or ``"ModelExchange"``.
    """

    def __init__(self, label: str, md: ModelDescription, folder: str, interface: str) -> None:
        self.label = label
        self.md = md
        self.fmi3 = md.fmiVersion.startswith("3")
        self.cs = interface == "CoSimulation"
        impl = md.coSimulation if self.cs else md.modelExchange
        cls = {
            (False, True): FMU2Slave,
            (False, False): FMU2Model,
            (True, True): FMU3Slave,
            (True, False): FMU3Model,
        }[(self.fmi3, self.cs)]
        self.prefix = "fmi3" if self.fmi3 else "fmi2"
        self.log: deque[str] = deque(maxlen=LOG_KEPT)
        token = md.instantiationToken if self.fmi3 else md.guid
        cwd = os.getcwd()  # FMPy loads from the binary's folder and, if that fails, stays there
        try:
            self.fmu = cls(
                guid=token,
                unzipDirectory=folder,
                modelIdentifier=impl.modelIdentifier,
                instanceName=md.modelName,
            )
        except Exception as exc:  # FMPy: missing binary, unloadable library, missing function
            raise FMUFileError(label, f"cannot load its binary: {exc}") from exc
        finally:
            os.chdir(cwd)
        self.component = None
        self.failed = False
        self._keep: list[Any] = []

    # -- calls --------------------------------------------------------------------------------

    def function(self, name: str):
        """The raw ctypes function ``name`` of the binary (argument types set by FMPy)."""
        return self.fmu._functions[name]

    def fail(self, call: str, status: int | None, detail: str | None = None, time=None):
        """Raise the FMUError of a failed ``call``."""
        self.failed = True
        text = detail or f"returned status {status_label(status)}"
        raise FMUError(self.label, call, text, status=status, log=tuple(self.log))

    def call(self, method: str, *args: Any, time: float | None = None) -> Any:
        """Call FMPy's method ``method`` and turn a bad status into an FMUError."""
        try:
            return getattr(self.fmu, method)(*args)
        except FMICallException as exc:
            self.fail(exc.function, exc.status, time=time)
        except FMUError:
            raise
        except Exception as exc:
            self.fail(f"{self.prefix}{method[0].upper()}{method[1:]}", None, str(exc), time=time)

    def _logger2(self, env, instance_name, status, category, message) -> None:
        self.log.append(f"[{status_label(status)}] {(message or b'').decode('utf-8', 'replace')}")

    def _logger3(self, env, status, category, message) -> None:
        self.log.append(f"[{status_label(status)}] {(message or b'').decode('utf-8', 'replace')}")

    # -- life ---------------------------------------------------------------------------------

    def instantiate(self) -> None:
        """Create the instance; a NULL instance (e.g. a wrong GUID) is an FMUError."""
        if self.fmi3:
            name = "fmi3InstantiateCoSimulation" if self.cs else "fmi3InstantiateModelExchange"
            try:
                self.fmu.instantiate(logMessage=self._logger3, loggingOn=False)
            except Exception:
                self.fail(name, None, "returned NULL (no instance: a wrong instantiation token?)")
        else:
            callbacks = fmi2CallbackFunctions()
            callbacks.logger = fmi2CallbackLoggerTYPE(self._logger2)
            callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
            callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
            addLoggerProxy(byref(callbacks))  # formats the FMU's printf-style arguments in C
            self._keep.append(callbacks)
            try:
                self.fmu.instantiate(callbacks=callbacks)
            except Exception:
                self.fail("fmi2Instantiate", None, "returned NULL (no instance: a wrong GUID?)")
        self.component = self.fmu.component

    def initialize(
        self,
        start_time: float,
        set_starts: Callable[[], None],
        set_inputs: Callable[[], None],
    ) -> None:
        """Set the start values, enter initialization at ``start_time`` (s), set inputs, exit."""
        if not self.fmi3:
            self.call("setupExperiment", None, start_time, time=start_time)
        set_starts()
        if self.fmi3:
            self.call("enterInitializationMode", None, start_time, time=start_time)
        else:
            self.call("enterInitializationMode", time=start_time)
        set_inputs()
        self.call("exitInitializationMode", time=start_time)

    def free(self) -> None:
        """Terminate (if instantiated) and free the instance, unload the library; errors ignored."""
        fmu, self.fmu = getattr(self, "fmu", None), None
        if fmu is None:
            return
        try:
            if self.component:
                try:  # terminate is not allowed after an Error or Fatal status
                    if self.failed:
                        raise RuntimeError("skipped")
                    fmu.terminate()
                except Exception:
                    pass
                fmu.freeInstance()
            else:
                fmu.freeLibrary()
        except Exception:
            pass
        self.component = None
