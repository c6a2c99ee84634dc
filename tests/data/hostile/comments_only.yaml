# Wrong: nothing but comments

# cell: {diameter_um: 13.7}
