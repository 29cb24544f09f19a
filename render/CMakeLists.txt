# Nothing to build yet: the renderer arrives with issue 5.
