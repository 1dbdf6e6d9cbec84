"""The FMI 2.0 Co-Simulation state machine the swarm-fmu slaves keep (section 4.2.4).

States: Instantiated, InitializationMode,
StepComplete, StepFailed (after a doStep returned fmi2Discard), Terminated, Error. Allowed:

    setupExperiment, enterInitializationMode   Instantiated
    exitInitializationMode                     InitializationMode
    setReal/Integer/Boolean/String             Instantiated, InitializationMode (inputs and
                                               parameters), StepComplete (inputs only: every
                                               parameter here is fixed)
    getReal/Integer/Boolean/String             InitializationMode, StepComplete, StepFailed,
                                               Terminated, Error
    doStep                                     StepComplete, communicationStepSize finite and
                                               > 0, currentCommunicationPoint finite
    terminate                                  StepComplete, StepFailed
    get/setFMUstate, reset, freeInstance       every state (setFMUstate restores the state's
                                               state machine too; reset is pythonfmu's: a new
                                               Python instance, back to Instantiated)

Anything else is refused: an illegal call sequence, an unknown value reference or one of
another type, setReal on an output, on a fixed parameter after exitInitializationMode, a
non-finite Real parameter (`+inf` only where a parameter says so), an Integer parameter outside
its [min, max] (declared in the XML), parameters the model's `validate()` rejects. A refused
call has no effect, logs exactly one message through the FMI logger, "<instance>: <fmi2Function>:
<variable>: <rule>", with the call's status (fmi2Error; fmi2Discard for a step the model could
not complete), and an fmi2Error moves the instance to the Error state (sticky, as FMI 2.0 and
the reference FMUs have it: only get, setFMUstate, reset and freeInstance work there).

This module holds the states and where each call is allowed (the messages of a refusal name
them); the base, swarm_fmu_slave.py, enforces them.
"""
from pythonfmu import Fmi2Causality

PARAM, INPUT, OUTPUT = Fmi2Causality.parameter, Fmi2Causality.input, Fmi2Causality.output

INSTANTIATED, INITIALIZATION_MODE, STEP_COMPLETE = "Instantiated", "InitializationMode", "StepComplete"
STEP_FAILED, TERMINATED, ERROR = "StepFailed", "Terminated", "Error"
DESCRIBING = "Describing"            # internal: pythonfmu reads the start values for the XML
STATES = {s: s for s in (INSTANTIATED, INITIALIZATION_MODE, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR)}
SET_STATES = frozenset((INSTANTIATED, INITIALIZATION_MODE, STEP_COMPLETE))
GET_STATES = frozenset((INITIALIZATION_MODE, STEP_COMPLETE, STEP_FAILED, TERMINATED, ERROR, DESCRIBING))
WHERE = {"fmi2SetupExperiment": "Instantiated", "fmi2EnterInitializationMode": "Instantiated",
         "fmi2ExitInitializationMode": "InitializationMode", "fmi2DoStep": "StepComplete",
         "fmi2Terminate": "StepComplete or StepFailed",
         "set": "Instantiated, InitializationMode or StepComplete",
         "get": "InitializationMode, StepComplete, StepFailed, Terminated or Error"}
