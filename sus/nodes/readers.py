"""Subscriptions a node takes from itself, never through its executor.

The node still owns them, so the graph lists them as its subscriptions, but its executor
neither wakes for them nor takes from them. Three nodes need that:
- a controller, woken by one of its state topics, takes the others when it needs them
  (sus.nodes.controller);
- the recorder keeps each message's info (its send time), which rclpy's EventsExecutor
  cannot hand to a callback, and of each /diagnostics message its writer
  (``TakeWithWriter``), which rclpy 7 does not give (sus.nodes.recorder);
- the real-time plant takes its commands and road samples once a step, when it steps,
  instead of being woken by each (sus.nodes.plant, sus.nodes.pacing); its commands with
  their writer (``TakeWithWriter``), which it names from the graph (``writer_gid``).
"""

import ctypes

from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy


def _never_called(*_):
    raise AssertionError('an own reader is never served by the executor')


class OwnReaders:
    """The raw (CDR bytes) subscriptions of ``node`` that its owner takes from."""

    def __init__(self, node):
        self.node = node
        self.subscriptions = []
        self._takes = {}   # {subscription: (take, handler)} of those not taken by ``take``
        self._wait_set = None

    def add(self, message_type, topic, qos, handler=_never_called, take=None):
        """A new subscription of ``node`` to ``topic``, taken here only; ``serve`` hands
        its messages to ``handler(data, info)``, or, given ``take`` (a TakeWithWriter), takes
        them with it and hands them to ``handler(data, info, writer GID)``."""
        subscription = self.node.create_subscription(
            message_type, topic, handler if take is None else _never_called, qos, raw=True)
        # Out of the node's list before its executor next looks at it.
        self.node._subscriptions.remove(subscription)
        self.subscriptions.append(subscription)
        if take is not None:
            self._takes[subscription] = (take, handler)
        self._wait_set = None
        return subscription

    @staticmethod
    def take(subscription):
        """(bytes, info) of the oldest message ``subscription`` holds, or None."""
        return subscription.handle.take_message(subscription.msg_type, True)

    def newest(self, subscription):
        """The bytes of the newest message ``subscription`` holds (the older ones are
        dropped), or None."""
        newest = None
        while (taken := self.take(subscription)) is not None:
            newest = taken[0]
        return newest

    def serve(self, subscriptions=None):
        """Hand every message ``subscriptions`` (default: all) hold, oldest first, to each
        one's handler."""
        takes = self._takes
        for subscription in self.subscriptions if subscriptions is None else subscriptions:
            own = takes.get(subscription)
            if own is None:
                take, handler = self.take, subscription.callback
            else:
                take, handler = own
            while (taken := take(subscription)) is not None:
                handler(*taken)

    def wait(self, timeout_ns, subscriptions=None):
        """Block until one of ``subscriptions`` (default: all) holds a message, for
        ``timeout_ns`` at most; those that do."""
        subscriptions = self.subscriptions if subscriptions is None else subscriptions
        if self._wait_set is None:
            self._wait_set = _rclpy.WaitSet(len(self.subscriptions), 0, 0, 0, 0, 0,
                                            self.node.context.handle)
        wait_set = self._wait_set
        wait_set.clear_entities()
        for subscription in subscriptions:
            wait_set.add_subscription(subscription.handle)
        wait_set.wait(max(int(timeout_ns), 0))
        ready = wait_set.get_ready_entities('subscription')
        return [s for s in subscriptions if s.handle.pointer in ready]

    def destroy(self):
        """Destroy every subscription, as the node destroys its own."""
        for subscription in self.subscriptions:
            self.node._subscriptions.append(subscription)
            self.node.destroy_subscription(subscription)
        self.subscriptions = []
        self._takes = {}
        self._wait_set = None


GID_SIZE = 16   # RMW_GID_STORAGE_SIZE (Jazzy)


class _Gid(ctypes.Structure):   # rmw_gid_t
    _fields_ = [('implementation_identifier', ctypes.c_char_p),
                ('data', ctypes.c_uint8 * GID_SIZE)]


def writer_gid(endpoint_gid):
    """The GID bytes ``TakeWithWriter`` gives of a writer, from the ``endpoint_gid`` the
    graph gives of it (rclpy's TopicEndpointInfo): the same GID_SIZE bytes."""
    return bytes(endpoint_gid[:GID_SIZE])


class _MessageInfo(ctypes.Structure):   # rmw_message_info_t
    _fields_ = [('source_timestamp', ctypes.c_int64), ('received_timestamp', ctypes.c_int64),
                ('publication_sequence_number', ctypes.c_uint64),
                ('reception_sequence_number', ctypes.c_uint64), ('publisher_gid', _Gid),
                ('from_intra_process', ctypes.c_bool)]


class _Allocator(ctypes.Structure):   # rcutils_allocator_t
    _fields_ = [(name, ctypes.c_void_p)
                for name in ('allocate', 'deallocate', 'reallocate', 'zero_allocate', 'state')]


class _Bytes(ctypes.Structure):   # rcl_serialized_message_t
    _fields_ = [('buffer', ctypes.POINTER(ctypes.c_uint8)), ('buffer_length', ctypes.c_size_t),
                ('buffer_capacity', ctypes.c_size_t), ('allocator', _Allocator)]


RCL_RET_OK = 0
RCL_RET_SUBSCRIPTION_TAKE_FAILED = 401


class TakeWithWriter:
    """Takes a raw message with its writer's GID, which rclpy 7 (Jazzy) leaves out of the
    message info it returns: rcl_take_serialized_message through ctypes, on the librcl
    rclpy has loaded, into one buffer that rmw grows as needed.

    Called with a subscription, it gives (bytes, {'source_timestamp', 'received_timestamp'},
    GID bytes) of its oldest message, or None.
    """

    def __init__(self):
        rcl, rcutils = ctypes.CDLL('librcl.so'), ctypes.CDLL('librcutils.so')
        # Called with arguments of ctypes types made once (no argtypes to convert them by):
        # with argtypes, and the pointer fetched from the handle each call, an empty take
        # cost 2.3 times rclpy's take_message; 1.3 times without.
        self._take = rcl['rcl_take_serialized_message']   # this object's own
        self._take.restype = ctypes.c_int
        self._pointers = {}   # {subscription: its rcl_subscription_t *, a c_void_p}
        self._fini = rcutils.rcutils_uint8_array_fini
        self._fini.argtypes = [ctypes.POINTER(_Bytes)]
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcutils.rcutils_uint8_array_init.argtypes = [ctypes.POINTER(_Bytes), ctypes.c_size_t,
                                                     ctypes.POINTER(_Allocator)]
        allocator = rcutils.rcutils_get_default_allocator()
        self._message, self._info = _Bytes(), _MessageInfo()
        # Made once, not at each take.
        self._refs = ctypes.byref(self._message), ctypes.byref(self._info)
        # The GID's bytes in the info, copied out through a view: a third of bytes(array).
        start = _MessageInfo.publisher_gid.offset + _Gid.data.offset
        self._gid = memoryview(self._info).cast('B')[start:start + GID_SIZE]
        if rcutils.rcutils_uint8_array_init(self._refs[0], 4096,
                                            ctypes.byref(allocator)) != RCL_RET_OK:
            raise MemoryError('rcutils_uint8_array_init failed')

    def __call__(self, subscription):
        message, info = self._message, self._info
        pointer = self._pointers.get(subscription)
        if pointer is None:
            pointer = self._pointers[subscription] = ctypes.c_void_p(subscription.handle.pointer)
        code = self._take(pointer, *self._refs, None)
        if code == RCL_RET_SUBSCRIPTION_TAKE_FAILED:
            return None
        if code != RCL_RET_OK:
            raise RuntimeError(f'rcl_take_serialized_message on {subscription.topic_name} '
                               f'returned {code}')
        return (ctypes.string_at(message.buffer, message.buffer_length),
                {'source_timestamp': info.source_timestamp,
                 'received_timestamp': info.received_timestamp},
                self._gid.tobytes())

    def destroy(self):
        self._pointers.clear()
        self._gid.release()
        if self._message.buffer:
            self._fini(ctypes.byref(self._message))
