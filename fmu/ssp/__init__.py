"""SSP 1.0 (System Structure and Parameterization) export and import for blocks.

An ``.ssp`` is a zip holding ``SystemStructure.ssd`` (the components, their
connectors, the connections, parameter values, the default experiment) and the
component FMUs under ``resources/``. This package writes one from a diagram
(:func:`fmu.ssp.writer.export_ssp`: each block, or each ``--group`` of blocks,
one FMU from :mod:`fmu.export`) and reads one back as a diagram of ``fmu``
blocks (:func:`fmu.ssp.to_diagram.load_diagram`), which is how ``blocks run
figure1.ssp`` runs it. Every file read is checked first: the archive
(:mod:`fmu.ssp.archive`), the XML (:mod:`fmu.ssp.safe_xml`) and the SSP 1.0 rules
(:mod:`fmu.ssp.schema`, :mod:`fmu.ssp.references`). See docs/ssp.md.
"""
