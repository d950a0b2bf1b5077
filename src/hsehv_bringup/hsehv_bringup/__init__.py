"""hsehv_bringup: the hsehv graph (launch file, process group) and the end-to-end study."""
