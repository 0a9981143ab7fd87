import dualarm as da


def test_every_public_name_imports():
    for name in da.__all__:
        assert getattr(da, name) is not None, name


def test_error_classes_derive_from_builtins():
    assert issubclass(da.ModelError, ValueError)
    assert issubclass(da.LimitsError, ValueError)
    assert issubclass(da.InfeasibleTrajectory, ValueError)
    assert issubclass(da.UnreachablePose, ValueError)
    assert issubclass(da.ConfigError, ValueError)
    assert issubclass(da.SimulationDiverged, RuntimeError)
    for cls in (
        da.ModelError,
        da.LimitsError,
        da.InfeasibleTrajectory,
        da.UnreachablePose,
        da.ConfigError,
        da.SimulationDiverged,
    ):
        assert issubclass(cls, da.DualArmError)
