"""CP-SAT models: the only package of cpscene that imports ortools.

- ``cpsat``: the adapter (parameters, callbacks, statuses, versions);
- ``instances``: the instance-selection model of a ``Problem``;
- ``joint``: list choice and instance selection in one model;
- ``lists``: the list-stage model.
"""
