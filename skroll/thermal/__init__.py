"""Self-heating: conduction in the section (``conduction``) and its coupling to the rolling solve (``heating``)."""
