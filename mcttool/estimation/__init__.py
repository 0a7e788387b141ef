"""State estimation: a filterpy Kalman filter with disturbance states on the discrete model, and
the turbine's sensor set."""

from mcttool.estimation.kalman import (DisturbanceModel, EstimatorSettings, KalmanEstimator,
                                       mct_disturbance_model)
from mcttool.estimation.sensors import Sensor, SensorSuite, mct_sensor_suite

__all__ = ["DisturbanceModel", "EstimatorSettings", "KalmanEstimator", "mct_disturbance_model",
           "Sensor", "SensorSuite", "mct_sensor_suite"]
