"""
Messages as readable YAML text, the way ``ros2 topic echo`` prints them.

A pure walk over ``get_fields_and_field_types()`` of rosidl Python messages
(no rclpy, no rosidl_runtime_py): nested messages become mappings, arrays and
sequences lists, numpy values plain numbers. The text is PyYAML's block style
with the field order of the message, as ``rosidl_runtime_py.message_to_yaml``
(which ``ros2 topic echo`` uses) produces it, so output matches a real install:

    header:
      stamp:
        sec: 12
        nanosec: 500
      frame_id: needle_base
    covariance:
    - 0.0
    ...
"""
import array
import sys

import numpy
import yaml

DEFAULT_TRUNCATE_LENGTH = 128   # ros2 topic echo's default


def is_message(value) -> bool:
    """Return True for a rosidl message instance."""
    return hasattr(type(value), 'get_fields_and_field_types') and not isinstance(value, type)


def _convert(value, truncate_length, no_arr, no_str):
    if is_message(value):
        return message_to_dict(value, truncate_length, no_arr, no_str)
    if isinstance(value, (bytes, bytearray)):         # 'byte' fields
        more = truncate_length is not None and len(value) > truncate_length
        return ''.join(chr(c) for c in (value[:truncate_length] if more
                                        else value)) + ('...' if more else '')
    if isinstance(value, str):
        if no_str:
            return f'<string length: <{len(value)}>>'
        if truncate_length is not None and len(value) > truncate_length:
            return value[:truncate_length] + '...'
        return value
    if isinstance(value, (list, tuple, array.array, numpy.ndarray)):
        if no_arr:
            if isinstance(value, array.array):
                return f'<array type: {value.typecode}[{len(value)}]>'
            if isinstance(value, numpy.ndarray):
                return f'<array type: {value.dtype}, shape: {value.shape}>'
            return (f'<sequence type: {type(value[0]).__name__ if len(value) else "?"}, '
                    f'length: {len(value)}>')
        items = list(value)
        more = truncate_length is not None and len(items) > truncate_length
        if more:
            items = items[:truncate_length]
        out = [_convert(v, truncate_length, no_arr, no_str) for v in items]
        return out + ['...'] if more else out
    if isinstance(value, numpy.generic):
        return value.item()
    return value


def message_to_dict(msg, truncate_length=None, no_arr=False, no_str=False) -> dict:
    """Field name -> plain value (dicts, lists, numbers, strings), in field order."""
    return {name: _convert(getattr(msg, name), truncate_length, no_arr, no_str)
            for name in type(msg).get_fields_and_field_types()}


def to_yaml(value, truncate_length=DEFAULT_TRUNCATE_LENGTH, no_arr=False, no_str=False,
            flow_style=False) -> str:
    """YAML text of a message, or of one field of it (a nested message, list or scalar)."""
    data = _convert(value, truncate_length, no_arr, no_str)
    text = yaml.safe_dump(data, allow_unicode=True, width=sys.maxsize,
                          default_flow_style=flow_style, sort_keys=False)
    if text.endswith('\n...\n'):            # PyYAML ends a bare scalar document with '...'
        text = text[:-4]
    return text


def message_to_yaml(msg, truncate_length=DEFAULT_TRUNCATE_LENGTH, no_arr=False, no_str=False,
                    flow_style=False) -> str:
    """YAML text of one message (ends with a newline, no '---')."""
    if not is_message(msg):
        raise TypeError(f'not a ROS message: {type(msg).__name__}')
    return to_yaml(msg, truncate_length, no_arr, no_str, flow_style)


def get_field(msg, path: str):
    """
    Return the value at 'a.b.c' (like ``ros2 topic echo --field``); an integer part indexes a list.

    Raises ValueError naming the first part that does not exist.
    """
    value = msg
    done = []
    for part in [p for p in path.strip().split('.') if p]:
        if is_message(value):
            if part not in type(value).get_fields_and_field_types():
                fields = ', '.join(type(value).get_fields_and_field_types())
                raise ValueError(f"invalid field '{path}': {type(value).__name__}"
                                 f"{' at ' + '.'.join(done) if done else ''} has no field "
                                 f"'{part}' (fields: {fields})")
            value = getattr(value, part)
        elif (isinstance(value, (list, tuple, array.array, numpy.ndarray))
              and part.lstrip('-').isdigit()):
            try:
                value = value[int(part)]
            except IndexError:
                raise ValueError(f"invalid field '{path}': index {part} out of range "
                                 f'(length {len(value)})') from None
        else:
            raise ValueError(f"invalid field '{path}': '{'.'.join(done)}' is a "
                             f"{type(value).__name__}, it has no field '{part}'")
        done.append(part)
    return value
