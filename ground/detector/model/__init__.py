"""The networks: layer tables (``config``, no torch), blocks (``layers``), the detect head
(``head``), the builder (``model``) and reading / writing weights files (``convert``)."""
