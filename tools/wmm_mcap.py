"""wmm's own channels decoded as any reader of a trace would decode them.

`/wmm/state` and `/wmm/plot` are JSON in a trace written with `--encoding json` and Protobuf
(the default), with the schema the trace carries; `/wmm/events` is JSON in both. JSON is read
with `json`, Protobuf with the MCAP project's Protobuf support (`pip install
mcap-protobuf-support`, on Google's protobuf runtime) from the channel's own schema, then made
the dictionary the JSON would have been: fields absent where the message has none, lists for
repeated fields (a NaN stays a float NaN where the JSON has `null`).

    from wmm_mcap import Decoder
    decode = Decoder()
    for schema, channel, message in make_reader(f).iter_messages():
        state = decode(schema, channel, message)  # dict, or None for another encoding
"""

import json


def repeated(field):
    """Whether a field is repeated (protobuf 7 has `is_repeated`, older ones only `label`)."""
    if hasattr(field, "is_repeated"):
        return field.is_repeated
    return field.label == field.LABEL_REPEATED


def as_dict(message):
    """A Protobuf message as the dictionary its JSON twin parses to (a proto3 field without
    presence, as in Foxglove's schemas, always there)."""
    out = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        nested = field.message_type is not None
        if repeated(field):
            out[field.name] = [as_dict(v) for v in value] if nested else list(value)
        elif not getattr(field, "has_presence", True) or message.HasField(field.name):
            out[field.name] = as_dict(value) if nested else value
    return out


class Decoder:
    """decode(schema, channel, message): the message as a dictionary (JSON or Protobuf), None
    for other encodings (CDR)."""

    def __init__(self):
        self._protobuf = {}
        self._factory = None

    def __call__(self, schema, channel, message):
        if channel.message_encoding == "json":
            return json.loads(message.data)
        if channel.message_encoding != "protobuf":
            return None
        decode = self._protobuf.get(channel.id)
        if decode is None:
            if self._factory is None:
                from mcap_protobuf.decoder import DecoderFactory

                self._factory = DecoderFactory()
            decode = self._factory.decoder_for(channel.message_encoding, schema)
            if decode is None:
                raise ValueError(f"{channel.topic}: no Protobuf schema to decode it by")
            self._protobuf[channel.id] = decode
        return as_dict(decode(message.data))
