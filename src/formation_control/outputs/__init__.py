"""Output files of a run: written whole or not at all (:mod:`.atomic`), summary, Table 1,
arrays and figures (:mod:`.run_files`), the tidy Parquet table (:mod:`.parquet_table`),
and the one path from set-up to files (:mod:`.write_run`)."""
