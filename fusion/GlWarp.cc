// placeholder: work in progress
