"""The thesis notation as an interchange format (the implementation lives in ``gfstool.notation``)."""

from gfstool.notation import (  # noqa: F401
    HEADER_MAGIC,
    format_number,
    from_string,
    grid_indices,
    header,
    read_header,
    to_file_text,
    to_string,
)
