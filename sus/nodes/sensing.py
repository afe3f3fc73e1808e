"""Sensor mode over topics: the plant's sensor outputs and the controller's estimator.

With ``publish_sensors:=true`` the plant publishes, at every step right after the truth,
what each sensor of the vehicle (sus_plant.sensors, config/sensors.yaml) holds at that
step. A controller with ``measurement:=sensors`` subscribes to those topics only and turns
each step's readings into the Measurement its law reads (sus_controller.estimator). The
same objects run offline in sus.simulation.simulate_on_sensors, which a lockstep run
matches number for number. docs/sensors.md and docs/topics.md ("Sensors") give the rest.
"""

import numpy as np
from sensor_msgs.msg import JointState

from sus.cdr import joint_state_frame
from sus.config import ConfigError
from sus.nodes.interface import STATE_READER_QOS
from sus.topics import CORNER_NAMES, NS_PER_S, SENSOR_TOPICS, stamp_to_ns
from sus_controller.estimator import ESTIMATED, VelocityEstimator
from sus_plant import N_CORNERS
from sus_plant.sensors import make_sensors

#: The sensors the estimator reads, in the order of VelocityEstimator.update.
ESTIMATOR_INPUTS = ('corner_accelerometer', 'deflection_sensor')


class SensorOutputs:
    """The plant's sensor topics: each sensor's held reading, stamped with the step.

    Declares the ``sensors.*`` parameters of ``node`` (read-only, config/sensors.yaml) and
    a publisher per sensor of SENSOR_TOPICS, counted in the node's ``publications``.

    Parameters
    ----------
    node : rclpy Node (the plant)
    params : sus.nodes.parameters.NodeParameters of that node
    plant : sus_plant.Plant the sensors read
    qos : QoS of the plant's state topics
    """

    def __init__(self, node, params, plant, qos):
        params.declare_section('sensors')
        self.sensors = params.build('sensors', make_sensors, 1.0 / plant.step_s)
        self.plant = plant
        self.frames = {name: joint_state_frame(CORNER_NAMES, fields=('position',))
                       for name in SENSOR_TOPICS}
        self.step_ns = round(plant.step_s * NS_PER_S)
        self.publishers = tuple(
            node.publications.track(node.create_publisher(JointState, SENSOR_TOPICS[name], qos))
            for name in SENSOR_TOPICS)
        self.step = -1   # the step sampled last

    def publish(self, k):
        """Publish the readings at step ``k``; the sensors sample a step once, however many
        times its state is published (the plant repeats state 0 until it starts)."""
        if k != self.step:
            for name, reading in self.sensors.read(self.plant.outputs()).items():
                self.frames[name].views['position'][:] = reading
            self.step = k
        for publisher, frame in zip(self.publishers, self.frames.values(), strict=True):
            frame.set_stamp(k * self.step_ns)
            publisher.publish(frame.data())


class SensorInput:
    """A controller's measurement from the sensor topics, through the estimator.

    Declares the ``estimator.*`` parameters (config/sensors.yaml) and ``plant.rate_hz`` (the
    estimator's sample rate) of the controller; refuses a law that reads a field the
    estimator does not give.

    Parameters
    ----------
    params : sus.nodes.parameters.NodeParameters of the controller
    law_name : str
    reads : the Measurement fields the law reads
    """

    def __init__(self, params, law_name, reads):
        missing = [field for field in reads if field not in ESTIMATED]
        if missing:
            raise ConfigError(f'{params.source("measurement")}: measurement: {law_name} reads '
                              f'{", ".join(missing)}, which the sensors do not give')
        rate_hz = params.declare_section('plant', ['rate_hz'])['rate_hz']
        params.declare_section('estimator')
        self.estimator = params.build('estimator', VelocityEstimator, 1.0 / rate_hz)
        self.readings = {name: np.zeros(N_CORNERS) for name in ESTIMATOR_INPUTS}
        self.stamps = dict.fromkeys(ESTIMATOR_INPUTS, -1)
        self.estimated = -1   # stamp [ns] of the newest estimate

    def subscribe(self, node, on_estimate):
        """Subscriptions of ``node`` to the sensor topics the estimator reads; calls
        ``on_estimate(measurement, stamp_ns)`` once per step, when all have brought it."""
        self.estimator.reset()
        self.stamps = dict.fromkeys(ESTIMATOR_INPUTS, -1)
        self.estimated = -1
        self.on_estimate = on_estimate
        self.logger = node.get_logger()
        return [node.create_subscription(
                    JointState, SENSOR_TOPICS[name],
                    lambda message, name=name: self.on_reading(name, message), STATE_READER_QOS)
                for name in ESTIMATOR_INPUTS]

    def on_reading(self, name, message):
        if message.name != CORNER_NAMES or len(message.position) != N_CORNERS:
            self.logger.warning(f'ignoring a {SENSOR_TOPICS[name]} reading without the '
                                f'{N_CORNERS} corners in order', throttle_duration_sec=1.0)
            return
        self.readings[name][:] = message.position
        stamp_ns = stamp_to_ns(message.header.stamp)
        self.stamps[name] = stamp_ns
        if stamp_ns == self.estimated or any(stamp != stamp_ns
                                             for stamp in self.stamps.values()):
            return   # a step repeated while the plant waits to start, or one not complete
        if stamp_ns < self.estimated:
            self.estimator.reset()   # time went back: a new run
        self.estimated = stamp_ns
        self.on_estimate(self.estimator.update(*self.readings.values()), stamp_ns)
